"""batch_witnesses against the per-sample maps + witnesses path."""
from __future__ import annotations

import numpy as np
import pytest

from analysis.robot import BATCH_KEYS, RobotError, RobotModel, batch_witnesses, maps, witnesses


def _per_sample(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    rows = []
    for q in Q:
        m = maps(robot, q)
        s_j, c_j, s_g, c_g = witnesses(m)
        rows.append((m.p_c, s_j, c_j, s_g, c_g, np.linalg.norm(m.ee_position - m.shoulder_position), m.ee_position))
    return {k: np.array([r[i] for r in rows]) for i, k in enumerate(BATCH_KEYS)}


def test_batch_equals_per_sample(robot: RobotModel) -> None:
    rng = np.random.default_rng(21)
    Q = np.array([robot.random_configuration(rng) for _ in range(300)])
    # near-singular rows too: the stretch and its neighbourhood (s_min = 0.079 * elbow here)
    for k, e in enumerate((0.0, 1.26e-5, 1e-4, 1e-2)):
        Q[k, 7:] = [0.3, -0.5, 0.2, e, 0.1, 0.6, 0.4]
    got, ref = batch_witnesses(robot, Q), _per_sample(robot, Q)
    assert set(got) == set(BATCH_KEYS)
    for key in ("p_c", "ee_position", "reach", "s_min_J", "s_min_G"):
        assert got[key].shape == ref[key].shape
        np.testing.assert_allclose(got[key], ref[key], rtol=0, atol=1e-9, err_msg=key)
    for key in ("cond_J", "cond_G"):  # cond is huge at the stretch: compare where it is finite and sane
        sane = ref[key] < 1e8
        np.testing.assert_allclose(got[key][sane], ref[key][sane], rtol=1e-9, err_msg=key)
        assert np.all(got[key][~sane] > 1e8)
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
