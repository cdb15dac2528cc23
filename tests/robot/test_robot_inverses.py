"""The two damped least-squares sites: the three-tier J_oplus inverse and the Gamma reconstruction."""
from __future__ import annotations

import numpy as np
import pytest

from analysis.demo.robot import breve
from analysis.robot import (
    TIER_EXACT,
    TIER_HOLD,
    TIER_TIKHONOV,
    DampedInverse,
    RobotError,
    maps,
    reconstruct_velocity,
    s_min_and_cond,
    tikhonov_pinv,
)

SOFT, HARD, DAMP = 0.025, 0.002, 0.004


def _orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    return Q * np.sign(np.diag(R))


def _with_singular_values(s: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J = U diag(s) V^T (6x7) with known singular values; returns (J, U, V)."""
    rng = np.random.default_rng(seed)
    U, V = _orthogonal(rng, 6), _orthogonal(rng, 7)
    S = np.zeros((6, 7))
    S[np.arange(6), np.arange(6)] = s
    return U @ S @ V.T, U, V


def _expected_tikhonov(s: np.ndarray, U: np.ndarray, V: np.ndarray, lam: float) -> np.ndarray:
    """V diag(s/(s^2+lam^2)) U^T from the construction, not from an SVD of J."""
    D = np.zeros((7, 6))
    D[np.arange(6), np.arange(6)] = s / (s * s + lam * lam)
    return V @ D @ U.T


SPECTRUM = np.array([1.3, 0.9, 0.6, 0.4, 0.2, 0.0])


@pytest.mark.parametrize(
    ("s_min", "tier"),
    [
        (SOFT * (1 + 1e-9), TIER_EXACT),
        (SOFT * (1 - 1e-9), TIER_TIKHONOV),
        (HARD * (1 + 1e-6), TIER_TIKHONOV),
        (HARD * (1 - 1e-6), TIER_HOLD),
        (0.15, TIER_EXACT),
    ],
)
def test_tier_switches_exactly_at_the_floors(s_min: float, tier: int) -> None:
    s = SPECTRUM.copy()
    s[-1] = s_min
    J, U, V = _with_singular_values(s)
    inv = DampedInverse(SOFT, HARD, DAMP)
    J_pinv, got_tier, lam, got_s_min = inv(J)
    assert got_tier == tier
    assert got_s_min == pytest.approx(s_min, rel=1e-12)
    if tier == TIER_EXACT:
        assert lam == 0.0
        np.testing.assert_allclose(J_pinv, np.linalg.pinv(J), atol=1e-10)
        np.testing.assert_allclose(J @ J_pinv, np.eye(6), atol=1e-10)
    elif tier == TIER_TIKHONOV:
        assert lam == pytest.approx(max(DAMP, SOFT - s_min), rel=1e-9)
        np.testing.assert_allclose(J_pinv, _expected_tikhonov(s, U, V, lam), atol=1e-10)
    else:  # no good inverse yet: the exact pseudo-inverse
        np.testing.assert_allclose(J_pinv, np.linalg.pinv(J), rtol=1e-6)


def test_lambda_formula_both_branches() -> None:
    inv = DampedInverse(SOFT, HARD, DAMP)
    for s_min, expected in ((0.024, DAMP), (0.021, DAMP), (0.010, SOFT - 0.010), (0.003, SOFT - 0.003)):
        s = SPECTRUM.copy()
        s[-1] = s_min
        J, U, V = _with_singular_values(s, seed=2)
        _, tier, lam, _ = inv(J)
        assert tier == TIER_TIKHONOV and lam == pytest.approx(expected, rel=1e-9)


def test_hold_returns_the_last_good_inverse() -> None:
    inv = DampedInverse(SOFT, HARD, DAMP)
    s = SPECTRUM.copy()
    s[-1] = 0.1
    good, tier0, _, _ = inv(_with_singular_values(s, 3)[0])
    s[-1] = 1e-4
    held, tier, lam, s_min = inv(_with_singular_values(s, 4)[0])
    assert (tier0, tier, lam) == (TIER_EXACT, TIER_HOLD, 0.0)
    assert held is good and s_min == pytest.approx(1e-4, rel=1e-9)
    # a Tikhonov result becomes the new last good one, with its lambda carried into the hold
    s[-1] = 0.01
    damped, tier1, lam1, _ = inv(_with_singular_values(s, 5)[0])
    s[-1] = 0.0
    held2, tier2, lam2, _ = inv(_with_singular_values(s, 6)[0])
    assert tier1 == TIER_TIKHONOV and tier2 == TIER_HOLD
    assert held2 is damped and lam2 == lam1 == pytest.approx(SOFT - 0.01)
    np.testing.assert_array_equal(held2, damped)
    with pytest.raises(ValueError):  # read-only: the held inverse cannot be edited in place
        held2[0, 0] = 1.0
    inv.reset()
    assert inv.last_good is None


def test_bad_floors_are_rejected() -> None:
    with pytest.raises(RobotError, match="hard_floor < soft_floor"):
        DampedInverse(0.01, 0.02, 0.0)
    with pytest.raises(RobotError, match="damping"):
        DampedInverse(0.02, 0.01, -1.0)


def test_tikhonov_pinv_values() -> None:
    s = np.array([2.0, 1.0, 0.5, 0.1, 0.01, 1e-5])
    J, U, V = _with_singular_values(s, 7)
    for lam in (0.0, 1e-3, 0.05, 1.0):
        np.testing.assert_allclose(tikhonov_pinv(J, lam), _expected_tikhonov(s, U, V, lam), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(tikhonov_pinv(J, 0.0), np.linalg.pinv(J, rcond=1e-12), rtol=1e-6)
    assert np.all(np.isfinite(tikhonov_pinv(np.zeros((6, 7)), 0.0)))


@pytest.fixture(scope="module")
def gamma() -> np.ndarray:
    robot = breve()
    return maps(robot, robot.home()).Gamma


def test_reconstruct_velocity_against_normal_equations(gamma: np.ndarray) -> None:
    rng = np.random.default_rng(8)
    y = rng.standard_normal(12)
    s_min = np.linalg.svd(gamma, compute_uv=False)[-1]
    for floor, damping in ((0.2, 1e-4), (0.05, 1e-3), (0.0, 0.01)):
        v, lam, got_s_min = reconstruct_velocity(gamma, y, floor, damping)
        assert got_s_min == pytest.approx(s_min, rel=1e-10)
        assert lam == pytest.approx(max(damping, floor**2 - s_min**2), rel=1e-12)
        expected = np.linalg.solve(gamma.T @ gamma + lam * np.eye(13), gamma.T @ y)
        np.testing.assert_allclose(v, expected, rtol=1e-8, atol=1e-10)
    # weighted: W Gamma and W y
    w = rng.uniform(0.2, 3.0, 12)
    v, lam, sw = reconstruct_velocity(gamma, y, 0.3, 1e-4, weights=w)
    A = gamma * w[:, None]
    assert sw == pytest.approx(np.linalg.svd(A, compute_uv=False)[-1], rel=1e-10)
    np.testing.assert_allclose(v, np.linalg.solve(A.T @ A + lam * np.eye(13), A.T @ (w * y)), rtol=1e-8, atol=1e-10)


def test_reconstruct_velocity_tends_to_least_squares(gamma: np.ndarray) -> None:
    rng = np.random.default_rng(9)
    y = rng.standard_normal(12)
    assert np.linalg.matrix_rank(gamma) == 12  # full row rank
    v, lam, _ = reconstruct_velocity(gamma, y, floor=0.0, damping=1e-14)
    assert lam == 1e-14
    ref = np.linalg.lstsq(gamma, y, rcond=None)[0]  # minimum-norm solution
    np.testing.assert_allclose(v, ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(gamma @ v, y, atol=1e-9)
    # the generalized velocity that produced y is recovered up to Gamma's null space
    v_true = rng.standard_normal(13)
    v_rec, _, _ = reconstruct_velocity(gamma, gamma @ v_true, 0.0, 0.0)
    null = np.linalg.svd(gamma)[2][-1]
    np.testing.assert_allclose(v_rec, v_true - null * (null @ v_true), atol=1e-10)


def test_non_finite_matrices_are_clear_errors_or_nan(gamma: np.ndarray) -> None:
    bad = gamma.copy()
    bad[2, 3] = np.nan
    with pytest.raises(RobotError, match="non-finite"):
        reconstruct_velocity(bad, np.zeros(12), 0.05, 0.0)
    with pytest.raises(RobotError, match="y has non-finite"):
        reconstruct_velocity(gamma, np.full(12, np.inf), 0.05, 0.0)
    with pytest.raises(RobotError, match="damped_inverse: the 12x13 matrix has non-finite"):
        DampedInverse(SOFT, HARD, DAMP)(bad)
    assert all(np.isnan(x) for x in s_min_and_cond(bad))


def test_reconstruct_velocity_bad_shapes(gamma: np.ndarray) -> None:
    with pytest.raises(RobotError, match="do not match"):
        reconstruct_velocity(gamma, np.zeros(11), 0.05, 0.0)
    with pytest.raises(RobotError, match="weights"):
        reconstruct_velocity(gamma, np.zeros(12), 0.05, 0.0, weights=-np.ones(12))
