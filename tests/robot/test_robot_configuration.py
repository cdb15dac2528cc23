"""Configurations from logged signals: joints by name (any order, extras, renames), base pose,
continuous joints, ragged JointState arrays, and the errors naming what is missing."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from analysis.demo.robot import breve
from analysis.robot import RobotError, RobotModel, assemble_configuration, batch_configurations, batch_witnesses, joint_table

PANDA = Path(__file__).resolve().parents[2] / "analysis_YAMLs" / "robots" / "panda.urdf"
ARM = tuple(f"panda_joint{i}" for i in range(1, 8))


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    return RobotModel(PANDA, "fixed", "panda_hand_tcp", joints=ARM)


def test_joints_by_name_in_any_order_onto_the_model_order(panda: RobotModel) -> None:
    rng = np.random.default_rng(1)
    Q = np.array([panda.random_configuration(rng) for _ in range(20)])
    # the input in reverse order, with a gripper joint the model does not use
    cols = {name: Q[:, panda.joint(name).idx_q] for name in reversed(ARM)}
    cols["panda_finger_joint1"] = np.full(20, 0.04)
    np.testing.assert_array_equal(assemble_configuration(panda, cols), Q)
    # renamed input (a driver that logs "joint1".."joint7")
    renamed = {f"joint{i}": Q[:, i - 1] for i in range(1, 8)}
    out = assemble_configuration(panda, renamed, names={f"panda_joint{i}": f"joint{i}" for i in range(1, 8)})
    np.testing.assert_array_equal(out, Q)


def test_a_missing_joint_is_one_error_naming_it(panda: RobotModel) -> None:
    cols = {name: np.zeros(4) for name in ARM if name != "panda_joint4"}
    with pytest.raises(RobotError, match=r"/joint_states: the model 'panda' needs joint 'panda_joint4', which the input "
                                         r"lacks; the input has: panda_joint1, panda_joint2"):
        assemble_configuration(panda, cols, source="/joint_states")
    del cols["panda_joint6"]
    with pytest.raises(RobotError, match=r"needs joints 'panda_joint4', 'panda_joint6'"):
        assemble_configuration(panda, cols)
    with pytest.raises(RobotError, match=r"'panda_joint3' \(as 'j3'\)"):
        assemble_configuration(panda, {n: np.zeros(4) for n in ARM}, names={"panda_joint3": "j3"})
    bad = {name: np.zeros(4) for name in ARM}
    bad["panda_joint5"] = np.zeros(5)
    with pytest.raises(RobotError, match=r"joint 'panda_joint5' has shape \(5,\), expected \(N,\) with N = 4"):
        assemble_configuration(panda, bad)
    with pytest.raises(RobotError, match="fixed root: it takes no base pose"):
        assemble_configuration(panda, {n: np.zeros(4) for n in ARM}, base_position=np.zeros((4, 3)))


def test_free_flyer_base_pose_and_nan_rows() -> None:
    robot = breve()
    rng = np.random.default_rng(2)
    Q = np.array([robot.random_configuration(rng) for _ in range(10)])
    cols = {name: Q[:, robot.joint(name).idx_q] for name in robot.joint_names}
    with pytest.raises(RobotError, match="free-flyer root: it needs base_quaternion"):
        assemble_configuration(robot, cols, base_position=Q[:, :3])
    cols["joint2"] = cols["joint2"].copy()
    cols["joint2"][3] = np.nan  # a sample where the joint was not logged
    out = assemble_configuration(robot, cols, base_position=Q[:, :3], base_quaternion=Q[:, 3:7])
    np.testing.assert_array_equal(out[[0, 1, 2, 4]], Q[[0, 1, 2, 4]])
    w = batch_witnesses(robot, out)
    assert np.isnan(w["s_min_J"][3]) and np.all(np.isfinite(np.delete(w["s_min_J"], 3)))


def test_continuous_joint_is_cos_sin_and_matches_pinocchio(tmp_path: Path) -> None:
    path = tmp_path / "wheel.urdf"
    path.write_text(
        '<robot name="w"><link name="a"/><link name="b"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<link name="c"><inertial><mass value="1"/><origin xyz="0 0.1 0"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<joint name="spin" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>'
        '<joint name="slide" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/>'
        '<axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="1" velocity="1"/></joint></robot>'
    )
    robot = RobotModel(path, "fixed", "c")
    assert [j.kind for j in robot.joints] == ["revolute_unbounded", "prismatic"] and robot.nq == 3 and robot.nv == 2
    th, x = np.array([0.0, 1.0, -2.5]), np.array([0.1, 0.2, 0.3])
    Q = assemble_configuration(robot, {"spin": th, "slide": x})
    np.testing.assert_allclose(Q, np.stack([np.cos(th), np.sin(th), x], axis=1), atol=0)
    # hand-derived: the EE sits at R_z(theta) (0.3 + x, 0, 0)
    w = batch_witnesses(robot, Q)
    np.testing.assert_allclose(w["ee_position"], np.stack([(0.3 + x) * np.cos(th), (0.3 + x) * np.sin(th), 0 * th], 1),
                               atol=1e-15)
    data = robot.model.createData()
    for i, q in enumerate(Q):
        np.testing.assert_allclose(w["p_c"][i], pin.centerOfMass(robot.model, data, q), atol=1e-15)
    # a drifted (cos, sin) pair is normalized like a quaternion; a zero pair is a NaN row
    Qd = Q.copy()
    Qd[0, 0:2] *= 1.01
    Qd[1, 0:2] = 0.0
    clean, ok = batch_configurations(Qd, robot.nq, robot.unit_blocks)
    np.testing.assert_array_equal(ok, [True, False, True])
    np.testing.assert_allclose(clean[0], Q[0], atol=1e-15)
    # a single pose from positions, continuous joints as angles
    np.testing.assert_allclose(robot.configuration([1.0, 0.2]), [np.cos(1.0), np.sin(1.0), 0.2])


def test_joint_table_from_ragged_joint_states() -> None:
    # the gripper's joint appears from the third message on; effort arrays are empty
    names = [["a", "b"], ["b", "a"], ["a", "b", "finger"], ["finger", "a", "b"]]
    positions = [[1.0, 2.0], [20.0, 10.0], [3.0, 4.0, 0.04], [0.03, 5.0, 6.0]]
    t = joint_table(names, positions)
    assert list(t) == ["a", "b", "finger"]
    np.testing.assert_array_equal(t["a"], [1.0, 10.0, 3.0, 5.0])
    np.testing.assert_array_equal(t["b"], [2.0, 20.0, 4.0, 6.0])
    np.testing.assert_array_equal(t["finger"], [np.nan, np.nan, 0.04, 0.03])
    effort = joint_table(names, [[], [], [], []], wanted=["a"])
    assert np.all(np.isnan(effort["a"]))
    with pytest.raises(RobotError, match="4 name lists but 3 value lists"):
        joint_table(names, positions[:3])
