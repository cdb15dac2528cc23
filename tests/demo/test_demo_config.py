"""Campaign loading: the demo's variants, dotted-key overrides and the errors on bad input."""
from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from analysis.demo.campaign import DEFAULT_CAMPAIGN
from analysis.demo.config import CampaignError, flatten, load_campaign, unflatten

DEMO_TEXT = DEFAULT_CAMPAIGN.read_text()
#: the demo's base config with two variants and two seeds
GOOD = (re.sub(r"(?m)^seeds: \d+$", "seeds: 2", DEMO_TEXT[:DEMO_TEXT.index("variants:")])
        + "variants:\n  incumbent: {}\n  low_onset: {controller.base.gamma_regularization.floor: 0.02}\n")


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "campaign.yaml"
    p.write_text(text)
    return p


def test_demo_campaign_has_the_stable_variant_names_and_regimes():
    camp = load_campaign(DEFAULT_CAMPAIGN)
    assert len(camp.variants) == 9
    for name in ("incumbent", "low_onset", "incumbent_off", "low_onset_off"):
        assert name in camp.variants
    on = {v for v in camp.variants if camp.params(v)["mission.targeting"]}
    assert on == set(camp.variants) - {"incumbent_off", "low_onset_off"}
    assert camp.params("incumbent")["controller.base.gamma_regularization.floor"] == 0.05
    assert camp.params("low_onset")["controller.base.gamma_regularization.floor"] == 0.020
    assert camp.params("low_onset_off")["controller.base.gamma_regularization.floor"] == 0.020
    # the sweep varies floors and damping around the two, all targeting on
    swept = {k for v in on for k in camp.variants[v]}
    assert swept == {"controller.base.gamma_regularization.floor", "controller.base.gamma_regularization.damping"}


def test_runs_apply_overrides_seeds_and_cli_values(tmp_path):
    camp = load_campaign(write(tmp_path, GOOD))
    runs = camp.runs(duration=5.0)
    assert [(r.variant, r.seed) for r in runs] == [("incumbent", 0), ("incumbent", 1), ("low_onset", 0), ("low_onset", 1)]
    assert runs[2].params["controller.base.gamma_regularization.floor"] == 0.02
    assert runs[0].params["controller.base.gamma_regularization.floor"] == 0.05
    assert all(r.params["mission.duration"] == 5.0 for r in runs)
    assert runs[3].stem(True) == "low_onset_s1" and runs[3].stem(False) == "low_onset"
    assert camp.runs(seeds=1, variants=["low_onset"])[0].overrides == {"controller.base.gamma_regularization.floor": 0.02}


def test_override_of_unknown_key_names_file_line_variant_key_and_nearest(tmp_path):
    path = write(tmp_path, GOOD.replace("gamma_regularization.floor: 0.02", "gamma_regularisation.floor: 0.02"))
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    msg = str(err.value)
    line = GOOD.splitlines().index("  low_onset: {controller.base.gamma_regularization.floor: 0.02}") + 1
    assert f"{path}:{line}:" in msg
    assert "variant 'low_onset'" in msg
    assert "'controller.base.gamma_regularisation.floor'" in msg
    assert "did you mean 'controller.base.gamma_regularization.floor'" in msg
    assert "\n" not in msg


@pytest.mark.parametrize("text, needle", [
    (GOOD.replace("floor: 0.02}", "floor: low}"), "not the same kind of value"),
    (GOOD.replace("  low_onset:", "  low-onset:"), "must be an identifier"),
    (re.sub(r"(?m)^mission_id: .*\n", "", GOOD), "missing required key 'mission_id'"),
    (GOOD.replace("seeds: 2", "seeds: 0"), "must be at least 1"),
    (GOOD.replace("campaign: demo", "campaing: demo"), "did you mean 'campaign'"),
    (GOOD.replace("    rate: 50.0\n", ""), "missing parameter 'mission.rate' (a number)"),
    (GOOD.replace("    rate: 50.0\n", "    rate: 50.0\n    rat: 1.0\n"), "'mission.rat' is not a simulator parameter (did you mean 'mission.rate'?)"),
    (re.sub(r"target: \[[^\]]*\]", "target: [1.1, 0.0]", GOOD), "'mission.target' must be a list of 3 numbers"),
    (GOOD.replace("duration: 60.0", "duration: long"), "'mission.duration' must be a number"),
    ("campaign: [unclosed", "invalid YAML"),
])
def test_bad_campaigns_fail_with_one_line(tmp_path, text, needle):
    with pytest.raises(CampaignError) as err:
        load_campaign(write(tmp_path, text))
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_targeting_can_be_written_on_off(tmp_path):
    text = GOOD + '  quoted_off: {mission.targeting: "off"}\n  bare_off: {mission.targeting: off}\n'
    camp = load_campaign(write(tmp_path, text.replace("targeting: true", 'targeting: "on"')))
    assert camp.params("incumbent")["mission.targeting"] is True
    assert camp.params("quoted_off")["mission.targeting"] is False
    assert camp.params("bare_off")["mission.targeting"] is False


def test_unknown_variant_and_bad_cli_values(tmp_path):
    camp = load_campaign(write(tmp_path, GOOD))
    with pytest.raises(CampaignError, match="no variant 'low_onst'.*did you mean 'low_onset'"):
        camp.runs(variants=["low_onst"])
    with pytest.raises(CampaignError, match="--duration must be positive"):
        camp.runs(duration=0)
    with pytest.raises(CampaignError, match="--seeds must be at least 1"):
        camp.runs(seeds=0)
    with pytest.raises(CampaignError, match="cannot read"):
        load_campaign(tmp_path / "missing.yaml")


keys = st.text(alphabet="abcxyz_", min_size=1, max_size=4)
trees = st.recursive(st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(), st.text(max_size=3)),
                     lambda children: st.dictionaries(keys, children, min_size=1, max_size=3), max_leaves=12)


@given(st.dictionaries(keys, trees, min_size=1, max_size=4))
def test_flatten_unflatten_round_trip(tree):
    flat = flatten(tree)
    assert all(not isinstance(v, dict) for v in flat.values())
    assert unflatten(flat) == tree
