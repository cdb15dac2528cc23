"""Property tests (bounded example counts) of the damped inverses and the batch kinematics."""
from __future__ import annotations

import pickle

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from analysis.demo.robot import breve
from analysis.robot import (
    TIER_EXACT,
    TIER_HOLD,
    TIER_TIKHONOV,
    batch_witnesses,
    damped_inverse,
    maps,
    reconstruct_velocity,
    tikhonov_pinv,
)

ROBOT = breve()
spectra = st.lists(st.floats(1e-9, 10.0), min_size=6, max_size=6).map(lambda s: np.sort(np.array(s))[::-1])
seeds = st.integers(0, 2**32 - 1)


def _matrix(s: np.ndarray, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    V, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    S = np.zeros((6, 7))
    S[np.arange(6), np.arange(6)] = s
    return U @ S @ V.T


@settings(max_examples=60, deadline=None)
@given(s=spectra, seed=seeds, lam=st.floats(1e-4, 1.0))
@example(s=np.array([10.0, 1e-9, 1e-9, 1e-9, 1e-9, 1e-9]), seed=0, lam=1e-4)  # cond 1e10: J's own rounding shows
def test_tikhonov_gain_is_bounded_by_one_over_two_lambda(s: np.ndarray, seed: int, lam: float) -> None:
    # s / (s^2 + lam^2) <= 1 / (2 lam) for every s: the damped inverse cannot blow up
    J = _matrix(s, seed)
    gain = np.linalg.norm(tikhonov_pinv(J, lam), 2)
    assert gain <= 1.0 / (2.0 * lam) * (1 + 1e-9)
    # the largest filter factor, up to the rounding of J itself: forming U S V^T moves each
    # singular value by ~eps * s_max, which moves s / (s^2 + lam^2) by at most that / lam^2
    rounding = 64 * np.finfo(float).eps * s.max() / lam**2
    assert abs(gain - np.max(s / (s * s + lam * lam))) <= 1e-8 * gain + rounding


@settings(max_examples=60, deadline=None)
@given(s=spectra, seed=seeds, soft=st.floats(0.01, 0.2), hard_frac=st.floats(0.0, 0.9), damping=st.floats(0.0, 0.05))
def test_tier_is_a_function_of_s_min_and_the_floors(
    s: np.ndarray, seed: int, soft: float, hard_frac: float, damping: float
) -> None:
    hard = soft * hard_frac
    J = _matrix(s, seed)
    last = np.full((7, 6), 7.0)
    J_pinv, tier, lam, s_min = damped_inverse(J, soft, hard, damping, last_good=last, last_lambda=0.5)
    assert abs(s_min - s[-1]) <= 1e-12 * s[0] + 1e-15
    expected = TIER_EXACT if s_min > soft else (TIER_TIKHONOV if s_min > hard else TIER_HOLD)
    assert tier == expected
    if tier == TIER_HOLD:
        assert J_pinv is last and lam == 0.5
    else:
        assert lam == (0.0 if tier == TIER_EXACT else max(damping, soft - s_min))
        assert np.all(np.isfinite(J_pinv))


@settings(max_examples=40, deadline=None)
@given(seed=seeds, floor=st.floats(0.0, 0.3), damping=st.floats(1e-6, 0.1))
def test_reconstruction_solves_the_damped_normal_equations(seed: int, floor: float, damping: float) -> None:
    rng = np.random.default_rng(seed)
    Gamma = maps(ROBOT, ROBOT.random_configuration(rng)).Gamma
    y = rng.standard_normal(12)
    v, lam, _ = reconstruct_velocity(Gamma, y, floor, damping)
    # the optimality condition of min |Gamma v - y|^2 + lam |v|^2
    grad = Gamma.T @ (Gamma @ v - y) + lam * v
    assert np.linalg.norm(grad) <= 1e-9 * (np.linalg.norm(Gamma.T @ y) + 1.0)


@settings(max_examples=25, deadline=None)
@given(seed=seeds, n=st.integers(1, 40))
def test_batch_is_row_independent(seed: int, n: int) -> None:
    # each row's witnesses depend on that row alone: shuffling rows shuffles the results
    rng = np.random.default_rng(seed)
    Q = np.array([ROBOT.random_configuration(rng) for _ in range(n)])
    perm = rng.permutation(n)
    a, b = batch_witnesses(ROBOT, Q), batch_witnesses(ROBOT, Q[perm], chunk=7)
    for key in a:
        np.testing.assert_allclose(b[key], a[key][perm], rtol=1e-12, atol=1e-14)


def test_robot_model_pickles_small_and_equal() -> None:
    blob = pickle.dumps(ROBOT)
    assert len(blob) < 2000  # by URDF path (for process pools and Dask), not the whole model
    other = pickle.loads(blob)
    q = ROBOT.home()
    np.testing.assert_array_equal(maps(other, q).Gamma, maps(ROBOT, q).Gamma)
    np.testing.assert_array_equal(other.model.upperPositionLimit, ROBOT.model.upperPositionLimit)
