"""simulate_campaign and `checkin simulate`: files, names, seeds, parallel runs, clear errors."""
from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages

from analysis.cli import main as cli_main
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.provenance import REPO_ROOT


def states(path):
    return np.array([m.ros_msg.q for m in read_ros2_messages(str(path), topics=["/breve/state"])])


def test_default_campaign_path():
    assert DEFAULT_CAMPAIGN == REPO_ROOT / "analysis_YAMLs" / "campaigns" / "demo.yaml"
    assert DEFAULT_CAMPAIGN.is_file()


def test_parallel_seeded_runs_are_named_and_reproducible(tmp_path):
    out = tmp_path / "logs"
    paths = simulate_campaign(DEFAULT_CAMPAIGN, out, duration=2.0, rate=10.0, seeds=2,
                              variants=["low_onset", "incumbent_off"], jobs=2, progress=False)
    assert [p.name for p in paths] == ["low_onset_s0.mcap", "low_onset_s1.mcap", "incumbent_off_s0.mcap", "incumbent_off_s1.mcap"]
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in paths)   # no temp files left
    for p in paths:
        with open(p, "rb") as fh:
            meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}["breve_run"]
        variant, seed = p.stem.rsplit("_s", 1)
        assert (meta["variant"], meta["seed"]) == (variant, seed)
        assert json.loads(meta["params"])["mission.duration"] == 2.0
        assert len(states(p)) == 20
    # seeds differ (noise, disturbance); the same seed in one process gives the same run
    assert not np.array_equal(states(paths[0]), states(paths[1]))
    again = simulate_campaign(DEFAULT_CAMPAIGN, tmp_path / "again", duration=2.0, rate=10.0, seeds=2,
                              variants=["low_onset"], jobs=1, progress=False)
    np.testing.assert_array_equal(states(again[1]), states(paths[1]))


def test_first_seed_flies_another_seed_set(tmp_path, capsys):
    """``--first-seed S``: seeds S..S+N-1, named by their values; seed 1 of either set is one run."""
    out = tmp_path / "set"
    assert cli_main(["simulate", str(DEFAULT_CAMPAIGN), "--out", str(out), "--duration", "1", "--rate", "10",
                     "--variants", "incumbent", "--seeds", "2", "--first-seed", "1", "--jobs", "1"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["incumbent_s1.mcap", "incumbent_s2.mcap"]
    with open(out / "incumbent_s2.mcap", "rb") as fh:
        assert {m.name: m.metadata for m in make_reader(fh).iter_metadata()}["breve_run"]["seed"] == "2"
    first = simulate_campaign(DEFAULT_CAMPAIGN, tmp_path / "first", duration=1.0, rate=10.0, seeds=2,
                              variants=["incumbent"], jobs=1, progress=False)
    np.testing.assert_array_equal(states(first[1]), states(out / "incumbent_s1.mcap"))
    capsys.readouterr()
    assert cli_main(["simulate", str(DEFAULT_CAMPAIGN), "--out", str(out), "--first-seed", "-1"]) == 2
    assert "--first-seed must be at least 0, got -1" in capsys.readouterr().err


def test_single_seed_names_and_cli(tmp_path, capsys):
    out = tmp_path / "cli"
    code = cli_main(["simulate", str(DEFAULT_CAMPAIGN), "--out", str(out), "--duration", "1", "--rate", "10",
                     "--variants", "incumbent", "--seeds", "1", "--jobs", "1"])
    assert code == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == str(out / "incumbent.mcap")
    assert "simulate" not in captured.err      # a progress bar only on a terminal (stderr is captured here)
    assert (out / "incumbent.mcap").is_file()
    assert "also holds" not in captured.err
    (out / "old_run.mcap").write_bytes(b"")
    assert cli_main(["simulate", str(DEFAULT_CAMPAIGN), "--out", str(out), "--duration", "1", "--rate", "10",
                     "--variants", "incumbent", "--seeds", "1", "--jobs", "1"]) == 0
    assert "also holds 1 other log(s) this run did not write, e.g. old_run.mcap" in capsys.readouterr().err


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(DEFAULT_CAMPAIGN.read_text().replace("controller.base.gamma_regularization.floor: 0.020",
                                                        "controller.base.gamma_regularization.flor: 0.020", 1))
    out_of_range = tmp_path / "range.yaml"
    out_of_range.write_text(DEFAULT_CAMPAIGN.read_text().replace(
        "  low_onset:\n", "  low_onset:\n    controller.j_oplus.hard_floor: 0.5\n", 1))
    cases = [
        ([str(out_of_range)], "variant 'low_onset': controller.j_oplus: damped inverse: need 0 <= hard_floor < soft_floor"),
        ([str(bad)], "variant 'low_onset' overrides 'controller.base.gamma_regularization.flor'"),
        ([str(DEFAULT_CAMPAIGN), "--variants", "nope"], "no variant 'nope'"),
        ([str(DEFAULT_CAMPAIGN), "--jobs", "0"], "--jobs must be at least 1"),
        ([str(tmp_path / "missing.yaml")], "cannot read"),
    ]
    for argv, needle in cases:
        code = cli_main(["simulate", *argv, "--out", str(tmp_path / "o"), "--duration", "2", "--rate", "10"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2, argv
        assert len(err) == 1 and needle in err[0] and "Traceback" not in err[0], err


# --- fuzz: any override either plans or fails with one CampaignError line ----------------

import math  # noqa: E402

import pytest  # noqa: E402
import yaml  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from analysis.demo.campaign import plan  # noqa: E402
from analysis.demo.config import PARAMETERS, CampaignError  # noqa: E402

junk_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.booleans(), st.text(max_size=5),
    st.lists(st.floats(-5, 5), max_size=8), st.none(), st.just(0.0), st.just(-1.0), st.just(1e9),
)
keys = st.one_of(st.sampled_from(sorted(PARAMETERS)), st.text(alphabet="abc.xyz_", min_size=1, max_size=12))


def _yaml_value(v):
    if isinstance(v, float) and math.isnan(v):
        return ".nan"
    if isinstance(v, float) and math.isinf(v):
        return "-.inf" if v < 0 else ".inf"
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


def _fuzz(tmp_path, overrides, runs=None):
    body = "".join(f"    {k}: {_yaml_value(v)}\n" for k, v in overrides.items())
    text = DEFAULT_CAMPAIGN.read_text()
    text = text[:text.index("variants:")] + "variants:\n  fuzzed:\n" + (body or "    {}\n")
    path = tmp_path / "fuzz.yaml"
    path.write_text(text.replace("  fuzzed:\n    {}\n", "  fuzzed: {}\n"))
    try:
        plan(path, tmp_path / "out", duration=2.0, rate=10.0)
    except CampaignError as err:
        assert "\n" not in str(err) and str(path) in str(err)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(keys, junk_values, min_size=1, max_size=3))
def test_fuzzed_overrides_plan_or_fail_cleanly(tmp_path, overrides):
    _fuzz(tmp_path, overrides)


@pytest.mark.heavy
@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(keys, junk_values, min_size=1, max_size=6))
def test_fuzzed_overrides_plan_or_fail_cleanly_heavy(tmp_path, overrides):
    _fuzz(tmp_path, overrides)
