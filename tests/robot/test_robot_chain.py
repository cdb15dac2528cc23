"""The vectorized serial-chain kinematics against Pinocchio (the reference) on random configurations."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from analysis.demo.robot import BREVE_URDF
from analysis.robot import RobotError, RobotModel, batch_witnesses, chain_maps, maps
from analysis.robot.chain import quaternion_matrices


def test_chain_matches_pinocchio(robot: RobotModel) -> None:
    rng = np.random.default_rng(31)
    Q = np.array([robot.random_configuration(rng) for _ in range(150)])
    Q[0] = robot.neutral()
    got = chain_maps(robot.chain, Q)
    for i, q in enumerate(Q):
        m = maps(robot, q)
        for key in ("p_c", "J_com", "J_ee", "J_oplus", "Gamma", "ee_position", "ee_rotation", "reach_origin"):
            np.testing.assert_allclose(got[key][i], getattr(m, key), rtol=0, atol=1e-10, err_msg=f"{key} row {i}")


def test_quaternion_matrices_match_pinocchio() -> None:
    rng = np.random.default_rng(32)
    quat = rng.standard_normal((20, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    R = quaternion_matrices(quat)
    for k, (x, y, z, w) in enumerate(quat):
        np.testing.assert_allclose(R[k], pin.Quaternion(w, x, y, z).toRotationMatrix(), atol=1e-14)


def test_numpy_and_pinocchio_batches_agree_across_chunks(robot: RobotModel) -> None:
    rng = np.random.default_rng(33)
    Q = np.array([robot.random_configuration(rng) for _ in range(97)])
    a = batch_witnesses(robot, Q, method="numpy", chunk=10)
    b = batch_witnesses(robot, Q, method="pinocchio")
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-12, err_msg=key)
    with pytest.raises(RobotError, match="unknown method"):
        batch_witnesses(robot, Q, method="fortran")


def test_unsupported_joint_is_refused_by_numpy_and_served_by_pinocchio(tmp_path: Path) -> None:
    # a planar joint has no vectorized kinematics: "numpy" names it, "auto" falls back to the
    # per-sample Pinocchio reference and still gives the per-sample maps' witnesses
    text = BREVE_URDF.read_text()
    text = text.replace('<joint name="joint3" type="revolute">', '<joint name="joint3" type="planar">')
    path = tmp_path / "planar.urdf"
    path.write_text(text)
    robot = RobotModel(path, "free_flyer", "camera", reach_origin="shoulder")
    rng = np.random.default_rng(34)
    Q = np.array([robot.random_configuration(rng) for _ in range(5)])
    with pytest.raises(RobotError, match=r"planar\.urdf: .*joint 'joint3' is JointModelPlanar"):
        batch_witnesses(robot, Q, method="numpy")
    assert not robot.chain_supported
    got = batch_witnesses(robot, Q)
    for i, q in enumerate(Q):
        m = maps(robot, q)
        assert got["s_min_G"][i] == pytest.approx(np.linalg.svd(m.Gamma, compute_uv=False)[-1], rel=1e-12)
        np.testing.assert_allclose(got["p_c"][i], m.p_c, atol=1e-15)
