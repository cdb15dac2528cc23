"""Any robot from its URDF: random URDF trees (revolute, continuous, prismatic, fixed joints,
branches, any axis) with a fixed or a free-flyer root, checked against Pinocchio's own
per-sample calls (made here, not through analysis.robot) to 1e-10 and against finite differences.
"""
from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from analysis.demo.robot import BREVE, BREVE_URDF, breve
from analysis.robot import (
    FIXED_KEYS,
    RobotConfig,
    RobotError,
    RobotModel,
    batch_witnesses,
    chain_maps,
    ee_maps,
    jacobian_witnesses,
    task_jacobian,
    witness_keys,
)

TOL = 1e-10


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.17g}" for x in v)


def random_urdf(rng: np.random.Generator, n_links: int = 9) -> tuple[str, str]:
    """A random URDF tree and the name of its end-effector link.

    A main chain of ``n_links`` links to the EE, whose joints are drawn among revolute,
    continuous and prismatic (at least 6 of them, so the EE Jacobian has full rank) with
    some fixed joints in between, plus a side branch of 3 links off a random link of it; axes
    are unit axes or random directions, origins and inertials random.
    """
    parts = [_link("l0", rng)]
    movable = ["revolute", "revolute", "continuous", "prismatic"]
    main = ["l0"]
    n_fixed = 0
    for i in range(1, n_links):
        kind = "fixed" if (rng.random() < 0.2 and n_links - 1 - n_fixed > 6 and i > 1) else movable[int(rng.integers(0, 4))]
        n_fixed += kind == "fixed"
        parts.append(_joint(f"j{i}", kind, main[-1], f"l{i}", rng))
        parts.append(_link(f"l{i}", rng))
        main.append(f"l{i}")
    parent = main[int(rng.integers(0, len(main) - 1))]
    for i in range(3):
        kind = movable[int(rng.integers(0, 4))] if i else "fixed"
        parts.append(_joint(f"b{i}", kind, parent, f"bl{i}", rng))
        parts.append(_link(f"bl{i}", rng))
        parent = f"bl{i}"
    return f'<?xml version="1.0"?>\n<robot name="random">{"".join(parts)}</robot>\n', main[-1]


def _joint(name: str, kind: str, parent: str, child: str, rng: np.random.Generator) -> str:
    axis = np.eye(3)[int(rng.integers(0, 3))] if rng.random() < 0.5 else rng.standard_normal(3)
    axis = axis / np.linalg.norm(axis)
    xyz, rpy = rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)
    limit = {
        "revolute": '<limit lower="-2.5" upper="2.0" effort="10" velocity="2"/>',
        "prismatic": '<limit lower="-0.2" upper="0.3" effort="10" velocity="0.5"/>',
        "continuous": '<limit effort="10" velocity="2"/>',
    }.get(kind, "")
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><axis xyz="{_fmt(axis)}"/>{limit}</joint>')


def _link(name: str, rng: np.random.Generator) -> str:
    d = rng.uniform(0.01, 0.2, 3)
    return (
        f'<link name="{name}"><inertial><origin xyz="{_fmt(rng.uniform(-0.1, 0.1, 3))}" rpy="0 0 0"/>'
        f'<mass value="{rng.uniform(0.2, 5.0):.17g}"/><inertia ixx="{d[1] + d[2]:.17g}" ixy="0" ixz="0" '
        f'iyy="{d[0] + d[2]:.17g}" iyz="0" izz="{d[0] + d[1]:.17g}"/></inertial></link>'
    )


def _pinocchio_reference(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """Pinocchio per sample, on a fresh model built here from the URDF (not robot's buffers)."""
    root = (pin.JointModelFreeFlyer(),) if robot.is_free_flyer else ()
    model = pin.buildModelFromUrdf(str(robot.urdf_path), *root)
    data = model.createData()
    fid = model.getFrameId(robot.ee_frame)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("p_c", "J_ee", "J_com", "ee_position", "ee_rotation", "origin")}
    first = robot.reach_origin_joint_id
    for q in Q:
        out["J_com"].append(pin.jacobianCenterOfMass(model, data, q).copy())
        out["p_c"].append(pin.centerOfMass(model, data, q).copy())
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        out["J_ee"].append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).copy())
        out["ee_position"].append(data.oMf[fid].translation.copy())
        out["ee_rotation"].append(data.oMf[fid].rotation.copy())
        parent = data.oMi[model.parents[first]] if first else pin.SE3.Identity()
        out["origin"].append((parent * model.jointPlacements[first]).translation.copy() if first else np.zeros(3))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("root", ["fixed", "free_flyer"])
@pytest.mark.parametrize("seed", range(6))
def test_random_trees_match_pinocchio(tmp_path: Path, root: str, seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    text, ee = random_urdf(rng)
    path = tmp_path / f"random_{seed}.urdf"
    path.write_text(text)
    robot = RobotModel(path, root, ee)  # type: ignore[arg-type]
    assert robot.chain_supported
    Q = np.array([robot.random_configuration(rng) for _ in range(40)])
    ref = _pinocchio_reference(robot, Q)
    got = chain_maps(robot.chain, Q)
    for key, ref_key in (("p_c", "p_c"), ("J_com", "J_com"), ("J_ee", "J_ee"), ("ee_position", "ee_position"),
                         ("ee_rotation", "ee_rotation"), ("reach_origin", "origin")):
        np.testing.assert_allclose(got[key], ref[ref_key], rtol=0, atol=TOL, err_msg=key)
    w = batch_witnesses(robot, Q, chunk=16)
    assert set(w) == set(witness_keys(robot))
    J_task = ref["J_ee"][:, :, 6:].copy() if robot.is_free_flyer else ref["J_ee"]
    if robot.is_free_flyer:
        J_task[:, 0:3] -= ref["J_com"][:, :, 6:]
    s = np.linalg.svd(J_task, compute_uv=False)
    np.testing.assert_allclose(w["s_min_J"], s[:, -1], rtol=0, atol=TOL)
    # Yoshikawa's definition written out, sqrt(det(J J^T)) (J is 6 x n, n >= 6, of full rank)
    gram = J_task @ J_task.transpose(0, 2, 1)
    assert J_task.shape[2] >= 6 and np.all(s[:, -1] > 1e-6)
    np.testing.assert_allclose(w["manipulability"], np.sqrt(np.linalg.det(gram)), rtol=1e-8)
    np.testing.assert_allclose(w["reach"], np.linalg.norm(ref["ee_position"] - ref["origin"], axis=1), atol=TOL)
    for i in range(len(Q)):
        R = pin.Quaternion(w["ee_quaternion"][i, 3], *w["ee_quaternion"][i, :3]).toRotationMatrix()
        np.testing.assert_allclose(R, ref["ee_rotation"][i], atol=TOL)
    if robot.is_free_flyer:
        gamma = np.concatenate([ref["J_com"], np.broadcast_to(np.eye(3, robot.nv, 3), (len(Q), 3, robot.nv)),
                                ref["J_ee"] - np.concatenate([ref["J_com"], np.zeros_like(ref["J_com"])], axis=1)], axis=1)
        np.testing.assert_allclose(w["s_min_G"], np.linalg.svd(gamma, compute_uv=False)[:, -1], atol=TOL)
    # the per-sample Pinocchio method of batch_witnesses agrees with the vectorized one
    p = batch_witnesses(robot, Q, method="pinocchio")
    for key in w:
        np.testing.assert_allclose(p[key], w[key], rtol=1e-9, atol=TOL, err_msg=key)


@pytest.mark.parametrize("root", ["fixed", "free_flyer"])
def test_ee_jacobian_matches_finite_differences(tmp_path: Path, root: str) -> None:
    # independent of Pinocchio's Jacobians: central differences of its forward kinematics
    rng = np.random.default_rng(77)
    text, ee = random_urdf(rng, n_links=8)
    path = tmp_path / "fd.urdf"
    path.write_text(text)
    robot = RobotModel(path, root, ee)  # type: ignore[arg-type]
    data = robot.model.createData()
    h = 1e-6
    for _ in range(5):
        q = robot.random_configuration(rng)
        v = rng.standard_normal(robot.nv)
        J = chain_maps(robot.chain, q[None, :])["J_ee"][0]
        poses = []
        for sign in (1.0, -1.0):
            pin.framesForwardKinematics(robot.model, data, pin.integrate(robot.model, q, sign * h * v))
            f = data.oMf[robot.ee_frame_id]
            poses.append((f.translation.copy(), f.rotation.copy()))
        (pp, Rp), (pm, Rm) = poses
        fd = np.concatenate([(pp - pm) / (2 * h), pin.log3(Rp @ Rm.T) / (2 * h)])
        assert np.linalg.norm(J @ v - fd) <= 1e-7 * max(np.linalg.norm(fd), 1.0)


def test_breve_configured_like_any_robot_gives_its_witnesses() -> None:
    # the built-in robot through the generic path: URDF, free flyer, EE frame camera, and the
    # generic reach origin (joint1's mount point, which is where the shoulder frame sits)
    generic = RobotConfig(urdf=BREVE_URDF, root="free_flyer", ee_frame="camera").load()
    builtin = breve()
    assert builtin.config == BREVE and generic.reach_origin_frame_id is None
    rng = np.random.default_rng(3)
    Q = np.array([builtin.random_configuration(rng) for _ in range(200)])
    a, b = batch_witnesses(generic, Q), batch_witnesses(builtin, Q)
    for key in a:
        tol = 1e-15 if key == "reach" else 0.0
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=tol, err_msg=key)


def test_panda_like_use_joints_by_name_fingers_locked() -> None:
    urdf = Path(__file__).resolve().parents[2] / "analysis_YAMLs" / "robots" / "panda.urdf"
    arm = tuple(f"panda_joint{i}" for i in range(1, 8))
    full = RobotModel(urdf, "fixed", "panda_hand_tcp")
    assert full.joint_names == arm + ("panda_finger_joint1", "panda_finger_joint2") and full.nq == 9
    robot = RobotModel(urdf, "fixed", "panda_hand_tcp", joints=arm, locked={"panda_finger_joint1": 0.02,
                                                                              "panda_finger_joint2": 0.02})
    assert robot.joint_names == arm and (robot.nq, robot.nv, robot.n_arm) == (7, 7, 7)
    assert set(witness_keys(robot)) == set(FIXED_KEYS)
    # the locked fingers' mass stays in p_c: same as the full model with the fingers at 0.02
    rng = np.random.default_rng(9)
    Q = np.array([robot.random_configuration(rng) for _ in range(30)])
    Q_full = np.concatenate([Q, np.full((30, 2), 0.02)], axis=1)
    a, b = batch_witnesses(robot, Q), batch_witnesses(full, Q_full)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-12, atol=1e-13, err_msg=key)
    assert robot.total_mass == pytest.approx(full.total_mass, rel=1e-15)
    # position-only s_min_J: the 3 linear rows of the EE Jacobian
    pos = batch_witnesses(robot, Q, rows="position")
    for i in range(5):
        e = ee_maps(robot, Q[i])
        s_min, cond, manip = jacobian_witnesses(task_jacobian(robot, e.J_ee, rows="position"))
        assert pos["s_min_J"][i] == pytest.approx(s_min, rel=1e-12) and pos["cond_J"][i] == pytest.approx(cond, rel=1e-9)
        assert pos["manipulability"][i] == pytest.approx(np.sqrt(np.linalg.det(e.J_ee[:3] @ e.J_ee[:3].T)), rel=1e-9)
    # the generic reach origin of a fixed-base arm: joint 1's origin, 0.333 m above the base
    np.testing.assert_allclose(ee_maps(robot, Q[0]).reach_origin, [0.0, 0.0, 0.333], atol=1e-15)


def test_bad_config_is_one_clear_line(tmp_path: Path) -> None:
    urdf = Path(__file__).resolve().parents[2] / "analysis_YAMLs" / "robots" / "panda.urdf"
    with pytest.raises(RobotError, match=r"panda\.urdf: no frame named 'panda_hand_tpc' \(EE frame\) \(did you mean 'panda_hand_tcp'\?\)"):
        RobotModel(urdf, "fixed", "panda_hand_tpc")
    with pytest.raises(RobotError, match=r"panda\.urdf: joint: no joint named 'panda_joint9'.*did you mean"):
        RobotModel(urdf, "fixed", "panda_hand_tcp", joints=["panda_joint1", "panda_joint9"])
    with pytest.raises(RobotError, match=r"'panda_joint8' is a fixed joint in the URDF"):
        RobotModel(urdf, "fixed", "panda_hand_tcp", joints=["panda_joint8"])
    with pytest.raises(RobotError, match="both in joints and locked"):
        RobotModel(urdf, "fixed", "panda_hand_tcp", joints=["panda_joint1"], locked={"panda_joint1": 0.0})
    with pytest.raises(RobotError, match=r"unknown root 'floating'.*valid: \['fixed', 'free_flyer'\]"):
        RobotModel(urdf, "floating", "panda_hand_tcp")  # type: ignore[arg-type]
    with pytest.raises(RobotError, match="home has 3 positions, the model has 9 joints"):
        RobotModel(urdf, "fixed", "panda_hand_tcp", home=[0.0, 0.0, 0.0])
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="b"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
                      '<child link="missing"/></joint></robot>')
    with pytest.raises(RobotError, match=r"broken\.urdf: joint 'j': its child link 'missing' is not a link of the URDF"):
        RobotModel(broken, "fixed", "a")
    # a template's mapping: urdf relative to the template's folder, unknown keys named
    cfg = RobotConfig.from_mapping({"urdf": "robots/panda.urdf", "root": "fixed", "ee_frame": "panda_hand_tcp",
                                    "joints": list(arm_names())}, base_dir=urdf.parents[1])
    assert cfg.urdf == urdf and cfg.joints == arm_names() and cfg.load().nq == 7
    ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
    homed = RobotConfig.from_mapping({"urdf": str(urdf), "root": "fixed", "ee_frame": "panda_hand_tcp",
                                      "joints": list(arm_names()), "home": ready}).load()
    np.testing.assert_array_equal(homed.home(), ready)
    with pytest.raises(RobotError, match=r"m\.home: expected a list of joint positions"):
        RobotConfig.from_mapping({"urdf": "x", "root": "fixed", "ee_frame": "a", "home": "ready"}, source="m")
    with pytest.raises(RobotError, match=r"witnesses\.model: unknown key 'ee_fram' \(did you mean 'ee_frame'\?\)"):
        RobotConfig.from_mapping({"urdf": "x", "root": "fixed", "ee_fram": "a"}, source="witnesses.model")
    with pytest.raises(RobotError, match=r"m\.root: 'fixd' is not a root \(did you mean 'fixed'\?\)"):
        RobotConfig.from_mapping({"urdf": "x", "root": "fixd", "ee_frame": "a"}, source="m")


def arm_names() -> tuple[str, ...]:
    return tuple(f"panda_joint{i}" for i in range(1, 8))


def test_generic_model_pickles_by_config(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    text, ee = random_urdf(rng)
    path = tmp_path / "p.urdf"
    path.write_text(text)
    robot = RobotModel(path, "free_flyer", ee, locked={"j1": 0.3})
    blob = pickle.dumps(robot)
    assert len(blob) < 2000
    other = pickle.loads(blob)
    assert other.config == robot.config and other.joint_names == robot.joint_names and "j1" not in robot.joint_names
    q = robot.random_configuration(rng)
    np.testing.assert_array_equal(ee_maps(other, q).J_ee, ee_maps(robot, q).J_ee)
