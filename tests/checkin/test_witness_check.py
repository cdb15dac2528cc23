"""Witness check: recomputation from q against hand-checked configurations, flags, collapse."""
from __future__ import annotations

import numpy as np
import pytest

from analysis.checkin.signals import Signals
from analysis.checkin.witness_check import WitnessError, check_witnesses, collapse_together
from analysis.demo.robot import BREVE_URDF, breve
from analysis.robot import maps, witnesses
from analysis.schema.template import WitnessSpec

#: the built-in space robot, configured as any robot is (its template names the same)
MODEL = {"urdf": str(BREVE_URDF), "root": "free_flyer", "ee_frame": "camera", "reach_origin": "shoulder"}
SPEC = WitnessSpec(q_signal="q", compare={"p_c": "p_c", "s_min_J": "s_min_J", "s_min_G": "s_min_G"},
                   tolerance={"p_c": 1e-6, "s_min_J": 1e-6, "s_min_G": 1e-6}, collapse_floor=0.025, window="whole",
                   model=MODEL)


def _straightening(n: int = 40) -> np.ndarray:
    """home(), then the elbow (joint 4) opened toward straight: a path into the reach singularity."""
    robot = breve()
    q0 = robot.home()
    Q = np.repeat(q0[None], n, axis=0)
    Q[:, 7 + 3] = np.linspace(q0[7 + 3], 0.0, n)
    return Q


def _logged(Q: np.ndarray) -> Signals:
    robot = breve()
    rows = [(maps(robot, q), witnesses(maps(robot, q))) for q in Q]
    values = {
        "q": Q,
        "p_c": np.array([m.p_c for m, _ in rows]),
        "s_min_J": np.array([w[0] for _, w in rows]),
        "s_min_G": np.array([w[2] for _, w in rows]),
    }
    t = np.arange(len(Q), dtype=np.int64) * 10_000_000
    return Signals(t_ns=t, t_s=t / 1e9, values=values, units={"p_c": "m", "s_min_J": "1", "s_min_G": "1"})


def test_logged_witnesses_from_the_same_model_agree_and_collapse_together() -> None:
    sig = _logged(_straightening())
    res = check_witnesses(SPEC, sig, None)
    assert res.summary.flagged == ()
    assert max(res.summary.max_dev.values()) < 1e-9
    # the path ends at the stretched arm: both witnesses go to ~0 together
    assert sig.values["s_min_J"][-1] < 1e-9 and sig.values["s_min_G"][-1] < 1e-9
    assert res.summary.collapse_together is True
    assert res.summary.rank_correlation > 0.95


def test_a_logged_witness_that_disagrees_with_the_physics_is_flagged() -> None:
    sig = _logged(_straightening())
    sig.values["s_min_J"] = sig.values["s_min_J"] * 1.01  # a controller that logged a damped value
    res = check_witnesses(SPEC, sig, None)
    assert any(f.startswith("s_min_J") for f in res.summary.flagged)
    assert not any(f.startswith("p_c") for f in res.summary.flagged)
    dev = dict((name, value) for name, value, _ in res.metrics)["witness_dev_s_min_J"]
    assert dev == pytest.approx(0.01 * sig.values["s_min_J"].max() / 1.01, rel=1e-9)  # 1 % of the largest true value


def test_window_restricts_the_samples_checked() -> None:
    sig = _logged(_straightening())
    sig.values["s_min_G"][:10] += 1.0  # wrong only outside the window
    mask = np.zeros(len(sig.t_s), bool)
    mask[10:] = True
    assert check_witnesses(SPEC, sig, mask).summary.flagged == ()
    assert check_witnesses(SPEC, sig, None).summary.flagged


def test_collapse_needs_both_witnesses() -> None:
    s_j = np.linspace(0.1, 1e-6, 50)
    assert collapse_together(s_j, s_j * 0.9, 0.025)[0] is True
    assert collapse_together(s_j, s_j[::-1], 0.025)[0] is False  # G rises while J falls
    assert collapse_together(s_j + 0.05, s_j, 0.025)[0] is False  # J never below the floor


def test_q_of_the_wrong_shape_is_a_clear_error() -> None:
    sig = _logged(_straightening(5))
    sig.values["q"] = sig.values["q"][:, :7]
    with pytest.raises(WitnessError, match=r"signal 'q' must be \(N, 14\) configurations of the model, got shape \(5, 7\)"):
        check_witnesses(SPEC, sig, None)
