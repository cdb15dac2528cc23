"""batch_witnesses against the per-sample maps + witnesses path."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from analysis.robot import BATCH_KEYS, RobotError, RobotModel, batch_witnesses, maps, witnesses


def _per_sample(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    rows = []
    for q in Q:
        m = maps(robot, q)
        s_j, c_j, s_g, c_g = witnesses(m)
        rows.append({"p_c": m.p_c, "s_min_J": s_j, "cond_J": c_j, "s_min_G": s_g, "cond_G": c_g,
                     "reach": np.linalg.norm(m.ee_position - m.reach_origin), "ee_position": m.ee_position,
                     "manipulability": np.prod(np.linalg.svd(m.J_oplus[:, 6:], compute_uv=False)),
                     "ee_quaternion": pin.Quaternion(m.ee_rotation).coeffs()})
    ref = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    ref["ee_quaternion"] *= np.where(ref["ee_quaternion"][:, 3:4] < 0, -1.0, 1.0)  # the batch's sign: w >= 0
    return ref


def test_batch_equals_per_sample(robot: RobotModel) -> None:
    rng = np.random.default_rng(21)
    Q = np.array([robot.random_configuration(rng) for _ in range(300)])
    # near-singular rows too: the stretch and its neighbourhood (s_min = 0.079 * elbow here)
    for k, e in enumerate((0.0, 1.26e-5, 1e-4, 1e-2)):
        Q[k, 7:] = [0.3, -0.5, 0.2, e, 0.1, 0.6, 0.4]
    got, ref = batch_witnesses(robot, Q), _per_sample(robot, Q)
    assert set(got) == set(BATCH_KEYS)
    assert set(ref) == set(BATCH_KEYS)
    for key in ("p_c", "ee_position", "reach", "s_min_J", "s_min_G", "ee_quaternion"):
        assert got[key].shape == ref[key].shape
        np.testing.assert_allclose(got[key], ref[key], rtol=0, atol=1e-9, err_msg=key)
    for key in ("cond_J", "cond_G"):  # cond is huge at the stretch: compare where it is finite and sane
        sane = ref[key] < 1e8
        np.testing.assert_allclose(got[key][sane], ref[key][sane], rtol=1e-9, err_msg=key)
        assert np.all(got[key][~sane] > 1e8)
    # manipulability is the product of the 6 singular values: relative agreement, but row 0 is
    # the exact stretch, where s_min (and so the product) is rounding noise ~1e-17
    np.testing.assert_allclose(got["manipulability"], ref["manipulability"], rtol=1e-9, atol=1e-15)
    assert got["s_min_J"][1] == pytest.approx(ref["s_min_J"][1], rel=1e-6) and 5e-7 < ref["s_min_J"][1] < 2e-6


def test_batch_bad_rows_and_shape(robot: RobotModel) -> None:
    rng = np.random.default_rng(22)
    Q = np.array([robot.random_configuration(rng) for _ in range(5)])
    Q[1, 9] = np.nan
    Q[3, 3:7] = 0.0
    Q[4, 3:7] *= 1.001  # a logged quaternion a little off unit norm is normalized
    got = batch_witnesses(robot, Q)
    for key in BATCH_KEYS:
        bad = ~np.isfinite(got[key]) if got[key].ndim == 1 else ~np.all(np.isfinite(got[key]), axis=1)
        np.testing.assert_array_equal(bad, [False, True, False, True, False], err_msg=key)
    np.testing.assert_allclose(got["p_c"][4], maps(robot, Q[4]).p_c, atol=1e-12)
    with pytest.raises(RobotError, match=r"expected \(N, 14\)"):
        batch_witnesses(robot, np.zeros((3, 13)))
    empty = batch_witnesses(robot, np.zeros((0, 14)))
    assert empty["p_c"].shape == (0, 3) and empty["s_min_J"].shape == (0,)
