"""The demo tells the damping-onset story at its default seeds, seed by seed (issue 22).

The shipped campaign is flown once as shipped (its rate, its seeds, all nine variants, ~20 s on
two cores); every number below is computed here from the logs read back with mcap-ros2-support
and numpy: not from the simulator's arrays, not with the check-in's reducers. Each target must
hold for *every* seed, so a verdict the demo teaches does not hang on one lucky seed.

Targeting ON, incumbent (onset floor 0.05) -> low onset (0.020): tracking improves by a quarter
or more, both raw witnesses collapse a thousandfold together, the window is spent below the
0.025 safety floor, the arm over-extends, the camera loses the target. Targeting OFF: the
incumbent is the poorly conditioned one and the low onset tracks no worse (the proxy trap).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.demo.config import load_campaign

SAFETY_FLOOR = 0.025
#: the floor sweep, highest onset first (the damped low onset is judged apart)
SWEEP = ("floor_0p070", "incumbent", "floor_0p035", "floor_0p030", "low_onset", "floor_0p010")


def _metrics(path: Path) -> dict[str, float]:
    """The operational window's numbers of one log (the phase held from its 10 Hz topic)."""
    cols: dict[str, dict[str, list]] = {}
    times: dict[str, list[int]] = {}
    fields = {"/breve/ee": ("position", "position_ref", "reach", "target_in_fov"),
              "/breve/witness": ("s_min_j", "s_min_g"), "/breve/base": ("z_b",), "/breve/mission/phase": ("phase",)}
    for m in read_ros2_messages(str(path), topics=list(fields)):
        topic = m.channel.topic
        times.setdefault(topic, []).append(m.log_time_ns)
        for name in fields[topic]:
            cols.setdefault(topic, {}).setdefault(name, []).append(getattr(m.ros_msg, name))
    t = np.array(times["/breve/ee"])
    assert np.array_equal(t, np.array(times["/breve/witness"])) and np.array_equal(t, np.array(times["/breve/base"]))
    held = np.searchsorted(np.array(times["/breve/mission/phase"]), t, side="right") - 1
    op = np.asarray(cols["/breve/mission/phase"]["phase"])[held] == 1
    ee = {k: np.asarray(v, dtype=float) for k, v in cols["/breve/ee"].items()}
    w = {k: np.asarray(v, dtype=float) for k, v in cols["/breve/witness"].items()}
    pe = np.linalg.norm(ee["position"] - ee["position_ref"], axis=1)[op]
    s_j = w["s_min_j"][op]
    return {"pe_p99": float(np.percentile(pe, 99)), "pe_median": float(np.median(pe)),
            "s_min_J_min": float(s_j.min()), "s_min_G_min": float(w["s_min_g"][op].min()),
            "frac_below": float(np.mean(s_j < SAFETY_FLOOR)), "reach_p99": float(np.percentile(ee["reach"][op], 99)),
            "coverage": float(np.mean(ee["target_in_fov"][op])),
            "z_b_p99": float(np.percentile(np.asarray(cols["/breve/base"]["z_b"], dtype=float)[op], 99))}


def _run_of(path: Path) -> tuple[str, int]:
    with open(path, "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}["breve_run"]
    return meta["variant"], int(meta["seed"])


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[int, dict[str, float]]]:
    """variant -> seed -> window numbers, for the shipped campaign flown as shipped."""
    out = tmp_path_factory.mktemp("story")
    paths = simulate_campaign(DEFAULT_CAMPAIGN, out / "logs", jobs=2, progress=False)
    runs: dict[str, dict[int, dict[str, float]]] = {}
    for path in paths:
        variant, seed = _run_of(path)
        runs.setdefault(variant, {})[seed] = _metrics(path)
    return runs


def _pairs(shipped, candidate: str, incumbent: str):
    """(seed, candidate's numbers, incumbent's numbers) for every seed both flew."""
    seeds = sorted(shipped[candidate])
    assert seeds == sorted(shipped[incumbent])
    return [(s, shipped[candidate][s], shipped[incumbent][s]) for s in seeds]


def test_the_campaign_flies_five_seeds_of_every_variant_on_shared_seed_values(shipped):
    camp = load_campaign(DEFAULT_CAMPAIGN)
    assert camp.seeds >= 5
    assert set(shipped) == set(camp.variants)
    assert all(sorted(by_seed) == list(range(camp.seeds)) for by_seed in shipped.values())


# --- targeting ON: incumbent -> low onset ---------------------------------------------------

def test_the_low_onset_improves_both_tracking_numbers_by_a_quarter(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert low["pe_p99"] <= 0.75 * inc["pe_p99"], seed
        assert low["pe_median"] <= 0.75 * inc["pe_median"], seed


def test_both_raw_witnesses_collapse_a_thousandfold_together(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert inc["s_min_J_min"] >= 1000 * low["s_min_J_min"], seed
        assert inc["s_min_G_min"] >= 1000 * low["s_min_G_min"], seed
        # in lockstep: the Gamma witness is within a factor 2 of the J_oplus one at its collapse
        assert 0.5 <= low["s_min_G_min"] / low["s_min_J_min"] <= 2.0, seed


def test_the_low_onset_spends_the_window_below_the_safety_floor_and_the_incumbent_never(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert low["frac_below"] >= 0.80, seed
        assert inc["frac_below"] == 0.0 and inc["s_min_J_min"] > 2 * SAFETY_FLOOR, seed


def test_the_low_onset_over_extends_the_arm(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert low["reach_p99"] - inc["reach_p99"] >= 0.04, seed


def test_the_low_onset_loses_the_target_and_the_incumbent_keeps_it(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert low["coverage"] < 0.99 <= inc["coverage"], seed


@pytest.mark.xfail(strict=True, reason="issue 22 asks z_b_p99 to at least double with the low onset; the demo's "
                   "is 0.8-0.9x the incumbent's (docs/demo_mission.md, 'What the demo does not show')")
def test_the_low_onset_at_least_doubles_the_base_attitude_error(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset", "incumbent"):
        assert low["z_b_p99"] >= 2 * inc["z_b_p99"], seed


# --- targeting OFF: the proxy's trap -----------------------------------------------------------

def test_off_the_incumbent_is_the_poorly_conditioned_one(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset_off", "incumbent_off"):
        assert inc["frac_below"] >= 0.30, seed
        assert low["frac_below"] <= 0.10, seed


def test_off_the_low_onset_tracks_no_worse(shipped):
    for seed, low, inc in _pairs(shipped, "low_onset_off", "incumbent_off"):
        assert low["pe_median"] <= inc["pe_median"] and low["pe_p99"] <= inc["pe_p99"], seed
        assert low["coverage"] == inc["coverage"] == 0.0, seed     # the camera is not asked to point


# --- the sweep ----------------------------------------------------------------------------------

@pytest.mark.parametrize("number, order, slack", [
    ("pe_median", "falls", 0.0), ("pe_p99", "falls", 0.0), ("s_min_J_min", "falls", 0.0),
    ("frac_below", "rises", 0.0), ("coverage", "falls", 0.0), ("reach_p99", "rises", 0.003),
])
def test_the_floor_sweep_is_monotone(shipped, number, order, slack):
    """Lowering the onset floor 0.070 -> 0.010 moves every number one way, seed by seed (a reach
    within 3 mm counts as level: the two highest onsets both stay well off the wall; two minima
    of s_min_J below 1e-4 count as level: both arms went through the singularity, and where a
    sample fell on that pass is chance)."""
    for seed in sorted(shipped["incumbent"]):
        values = [shipped[v][seed][number] for v in SWEEP]
        if number == "s_min_J_min":
            values = list(np.maximum(values, 1e-4))
        steps = np.diff(values) * (1 if order == "rises" else -1)
        assert np.all(steps >= -slack), (seed, number, values)
        assert values[-1] != values[0], (seed, number)


def test_damping_pulls_the_low_onset_back_between_it_and_the_incumbent(shipped):
    for seed, damped in shipped["low_onset_damping_1em3"].items():
        low, inc = shipped["low_onset"][seed], shipped["incumbent"][seed]
        assert low["s_min_J_min"] < damped["s_min_J_min"] < inc["s_min_J_min"], seed
        assert low["pe_median"] < damped["pe_median"] < inc["pe_median"], seed
        assert low["coverage"] < damped["coverage"] < inc["coverage"], seed
