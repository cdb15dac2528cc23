"""The lockstep simulator against the step-by-step one it replaced, and its pieces against
analysis.robot's one-matrix reference functions.

The lockstep simulator (analysis.demo.simulate) must give every run exactly the arrays the
step-by-step reference (analysis.demo.reference) gives, bit for bit, whatever runs share its
batch: the same seeded draws, tiers, held inverses and witnesses. Only ``step_time`` (wall
time) may differ.
"""
from __future__ import annotations

import numpy as np
import pytest

from analysis.demo.controller import (
    ControllerError,
    cross3,
    cross3_rows,
    damped_inverse_rows,
    dots,
    norms,
    reconstruct_velocity_rows,
    turn_towards,
    turn_towards_rows,
)
from analysis.demo.mission import Mission
from analysis.demo.reference import simulate_run_stepwise
from analysis.demo.robot import breve
from analysis.demo.simulate import SIGNALS, run_rng, simulate_run, simulate_runs
from analysis.robot import TIER_EXACT, TIER_HOLD, TIER_TIKHONOV, RobotModel, damped_inverse, reconstruct_velocity

#: the regime runs of tests/demo/conftest.py, at its rate
REGIME_VARIANTS = ("incumbent", "low_onset", "incumbent_off", "low_onset_off")
SHORT_RATE = 25.0


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return breve()


def assert_same_run(new, old, label: str) -> None:
    """Every logged array equal, bit for bit (NaN where NaN), same dtype; step_time excepted."""
    assert new.n == old.n and new.seed == old.seed, label
    for name in SIGNALS:
        if name == "step_time":
            continue
        a, b = new.arrays[name], old.arrays[name]
        assert a.dtype == b.dtype and a.shape == b.shape, (label, name, a.dtype, b.dtype, a.shape, b.shape)
        if not np.array_equal(a, b, equal_nan=True):
            diff = np.abs(a.astype(float) - b.astype(float))
            first = int(np.argmax(np.any(diff.reshape(len(diff), -1) != 0, axis=1)))
            raise AssertionError(f"{label}: {name} differs from step {first} on (max |diff| {np.nanmax(diff):.3g})")
    assert np.all(new.arrays["step_time"] > 0)


def test_lockstep_batch_equals_the_step_by_step_runs(demo_campaign, robot):
    """The four regime runs of the campaign (60 s at 25 Hz: the low onset goes through the
    Tikhonov and hold tiers) flown together, against each flown alone step by step."""
    specs = demo_campaign.runs(variants=list(REGIME_VARIANTS), rate=SHORT_RATE)
    batch = simulate_runs([(s.params, s.seed) for s in specs], robot=robot)
    low = batch[[s.variant for s in specs].index("low_onset")]
    tiers = set(np.unique(low.arrays["tier"]).tolist())
    assert tiers == {TIER_EXACT, TIER_TIKHONOV, TIER_HOLD}          # every branch is exercised
    for spec, new in zip(specs, batch, strict=True):
        assert_same_run(new, simulate_run_stepwise(spec.params, spec.seed, robot=robot), spec.variant)


def test_a_run_does_not_depend_on_its_batch_mates(demo_campaign, robot):
    """Seeds, lengths and variants mixed in one call: each run is the run flown alone."""
    short = demo_campaign.runs(variants=["low_onset", "incumbent_off"], seeds=2, duration=6.0, rate=10.0)
    other_length = demo_campaign.runs(variants=["floor_0p010"], duration=4.0, rate=10.0)
    runs = [(s.params, s.seed) for s in [*short, *other_length]]
    together = simulate_runs(runs, robot=robot)
    for (params, seed), new in zip(runs, together, strict=True):
        assert_same_run(new, simulate_run(params, seed, robot=robot), f"{params['mission.targeting']} s{seed}")
        assert_same_run(new, simulate_run_stepwise(params, seed, robot=robot), f"stepwise s{seed}")
    assert not np.array_equal(together[0].arrays["q"], together[1].arrays["q"])   # seeds differ


@pytest.mark.heavy
def test_whole_default_campaign_equals_the_step_by_step_runs(demo_campaign, robot):
    specs = demo_campaign.runs()
    for spec, new in zip(specs, simulate_runs([(s.params, s.seed) for s in specs], robot=robot), strict=True):
        assert_same_run(new, simulate_run_stepwise(spec.params, spec.seed, robot=robot), spec.variant)


def test_one_draw_is_the_step_by_step_draws():
    """The step-by-step plant draws 3 + 3 + 7 normals to measure, then 6 for the disturbance,
    each step; the lockstep simulator draws all of them at once."""
    a, b = run_rng(7), run_rng(7)
    seq = np.concatenate([np.concatenate([a.standard_normal(3), a.standard_normal(3), a.standard_normal(7),
                                          a.standard_normal(6)]) for _ in range(200)])
    np.testing.assert_array_equal(b.standard_normal((200, 19)).ravel(), seq)


@pytest.mark.parametrize("hold", [True, False])
@pytest.mark.parametrize("rate", [50.0, 25.0, 7.0])
def test_vectorized_references_equal_the_scalar_ones(demo_campaign, rate, hold):
    m = Mission.from_params({**demo_campaign.params("incumbent"), "mission.rate": rate, "mission.hold_station": hold})
    times = [k * m.dt for k in range(m.n_steps)]
    R = np.eye(3)
    p, v = m.com_refs(np.arange(m.n_steps) * m.dt)
    pe, ve = m.ee_refs(np.arange(m.n_steps) * m.dt, R)
    np.testing.assert_array_equal(p, [m.com_ref(t)[0] for t in times])
    np.testing.assert_array_equal(v, [m.com_ref(t)[1] for t in times])
    np.testing.assert_array_equal(pe, [m.ee_ref(t, R)[0] for t in times])
    np.testing.assert_array_equal(ve, [m.ee_ref(t, R)[1] for t in times])


def test_row_helpers_equal_their_one_vector_versions():
    rng = np.random.default_rng(3)
    x, y = rng.standard_normal((500, 3)), rng.standard_normal((500, 3))
    x /= np.linalg.norm(x, axis=1)[:, None]
    y /= np.linalg.norm(y, axis=1)[:, None]
    y[0] = x[0]                                                    # parallel: no turn
    np.testing.assert_array_equal(norms(x * 3.7), [np.linalg.norm(r * 3.7) for r in x])
    np.testing.assert_array_equal(dots(x, y), [float(a @ b) for a, b in zip(x, y, strict=True)])
    np.testing.assert_array_equal(cross3_rows(x, y), [cross3(a, b) for a, b in zip(x, y, strict=True)])
    np.testing.assert_array_equal(turn_towards_rows(x, y), [turn_towards(a, b) for a, b in zip(x, y, strict=True)])
    assert not turn_towards_rows(x, y)[0].any()


def _spectrum_matrix(rng: np.random.Generator, s: np.ndarray) -> np.ndarray:
    U, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    V, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    S = np.zeros((6, 7))
    S[np.arange(6), np.arange(6)] = s
    return U @ S @ V.T


def test_damped_inverse_rows_is_the_three_tier_inverse_row_by_row():
    """Rows in every tier, each with its own floors, with and without a last good inverse,
    against analysis.robot.damped_inverse called on each row."""
    rng = np.random.default_rng(11)
    s_mins = [0.3, 0.0015, 0.0001, 0.0, 0.01, 0.0001]
    J = np.stack([_spectrum_matrix(rng, np.array([1.2, 0.8, 0.5, 0.3, 0.2, s])) for s in s_mins])
    soft = np.array([0.002, 0.002, 0.002, 0.002, 0.02, 0.002])
    hard = np.array([0.0002, 0.0002, 0.0002, 0.0002, 0.005, 0.0002])
    damping = np.array([0.0002, 0.0002, 0.0002, 0.0002, 0.004, 0.0002])
    last = rng.standard_normal((6, 7, 6))
    last_lambda = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    has_last = np.array([True, True, True, True, True, False])
    J_pinv, tier, lam, s_min = damped_inverse_rows(J, soft, hard, damping, last, last_lambda, has_last)
    assert tier.tolist() == [TIER_EXACT, TIER_TIKHONOV, TIER_HOLD, TIER_HOLD, TIER_TIKHONOV, TIER_HOLD]
    for i in range(len(J)):
        ref = damped_inverse(J[i], soft[i], hard[i], damping[i], last[i] if has_last[i] else None, last_lambda[i])
        np.testing.assert_array_equal(J_pinv[i], ref[0])
        assert (tier[i], lam[i], s_min[i]) == (ref[1], ref[2], ref[3])
    np.testing.assert_array_equal(J_pinv[2], last[2])                # held: the last good inverse itself
    assert lam[5] == 0.0                                             # hold with nothing held: exact, lambda 0


def test_reconstruct_velocity_rows_is_the_gamma_site_row_by_row(robot):
    rng = np.random.default_rng(5)
    from analysis.robot import maps

    G = np.stack([maps(robot, robot.random_configuration(rng)).Gamma for _ in range(5)])
    y = rng.standard_normal((5, 12))
    w = np.abs(rng.standard_normal((5, 12)))
    w[1, 9:] = 0.0                                                   # targeting off
    floor = np.array([0.05, 0.02, 0.5, 0.0, 0.05])
    damping = np.array([1e-4, 1e-3, 0.0, 0.0, 1.0])
    v, lam, s_min = reconstruct_velocity_rows(G, y, floor, damping, w)
    for i in range(5):
        ref = reconstruct_velocity(G[i], y[i], floor[i], damping[i], w[i])
        np.testing.assert_array_equal(v[i], ref[0])
        assert (lam[i], s_min[i]) == (ref[1], ref[2])
    bad = y.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ControllerError, match=r"non-finite values \(batch rows \[3\]\)"):
        reconstruct_velocity_rows(G, bad, floor, damping, w)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_diverging_run_fails_with_a_controller_error(demo_campaign, robot):
    params = {**demo_campaign.params("incumbent"), "controller.com.gain": 1e308, "mission.duration": 2.0,
              "mission.rate": 10.0}
    with pytest.raises(ControllerError, match="the run diverged"):
        simulate_run(params, 0, robot=robot)
