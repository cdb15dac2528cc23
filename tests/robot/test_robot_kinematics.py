"""Kinematics of the breve model checked against finite differences and hand computations."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from analysis.demo.robot import BREVE_URDF, breve
from analysis.robot import RobotError, RobotModel, maps, witnesses

H = 1e-6  # central-difference step: truncation ~h^2, round-off ~eps/h, both far below 1e-7


def _rot(q: np.ndarray) -> np.ndarray:
    """Base rotation from the stored (x, y, z, w) quaternion, written out by hand."""
    x, y, z, w = q[3:7] / np.linalg.norm(q[3:7])
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _poses(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p_c, camera position, camera rotation by forward kinematics only (no Jacobians)."""
    data = robot.model.createData()
    p_c = pin.centerOfMass(robot.model, data, q).copy()
    pin.framesForwardKinematics(robot.model, data, q)
    cam = data.oMf[robot.ee_frame_id]
    return p_c, cam.translation.copy(), cam.rotation.copy()


def test_model_shape_and_mass(robot: RobotModel) -> None:
    assert (robot.nq, robot.nv, robot.n_arm) == (14, 13, 7)
    masses = [float(m.get("value")) for m in ET.parse(BREVE_URDF).getroot().iter("mass")]
    assert robot.total_mass == pytest.approx(sum(masses), rel=1e-12)
    base_mass = float(ET.parse(BREVE_URDF).getroot().find("link[@name='base']/inertial/mass").get("value"))
    assert base_mass == 500.0 and 5.0 < robot.total_mass - base_mass < 40.0  # a few kg per link
    # 0.5 m from the shoulder to the camera with the arm straight (neutral), camera axis = arm axis
    m = maps(robot, robot.neutral())
    assert np.linalg.norm(m.ee_position - m.reach_origin) == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(m.reach_origin, [0.8, 0.0, 0.0], atol=1e-15)  # 5 cm off the +x face
    np.testing.assert_allclose(m.ee_rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-12)
    assert np.all(np.isfinite(robot.arm_lower)) and np.all(robot.arm_upper - robot.arm_lower > 1.0)


def test_gamma_matches_finite_differences(robot: RobotModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(8):
        q = robot.random_configuration(rng)
        v = rng.standard_normal(robot.nv)
        m = maps(robot, q)
        y = m.Gamma @ v
        qp, qm = robot.integrate(q, v, H), robot.integrate(q, v, -H)
        (cp, ep, Rep), (cm, em, Rem) = _poses(robot, qp), _poses(robot, qm)
        v_c = (cp - cm) / (2 * H)
        Rp, Rm = _rot(qp), _rot(qm)
        # R(q+) R(q-)^T is a rotation expressed in the world: bring it to the base frame
        omega_b = _rot(q).T @ pin.log3(Rp @ Rm.T) / (2 * H)
        nu_e = np.concatenate([(ep - em) / (2 * H), pin.log3(Rep @ Rem.T) / (2 * H)])
        fd = np.concatenate([v_c, omega_b, nu_e - np.concatenate([v_c, np.zeros(3)])])
        assert np.linalg.norm(y - fd) <= 1e-7 * np.linalg.norm(fd)
        # each block on its own, so a small block cannot hide behind a large one
        for sl in (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)):
            assert np.linalg.norm(y[sl] - fd[sl]) <= 1e-7 * max(np.linalg.norm(fd[sl]), 1e-2)
        # v[3:6] is omega_b itself, and the base-linear columns of J_oplus vanish (rigid shift)
        np.testing.assert_allclose(y[3:6], v[3:6], rtol=0, atol=0)
        np.testing.assert_allclose(m.J_oplus[:3, :3], 0.0, atol=1e-12)
        np.testing.assert_allclose(m.J_com[:, :3], _rot(q), atol=1e-12)


def test_com_hand_computation_and_not_the_base(robot: RobotModel) -> None:
    model = robot.model
    rng = np.random.default_rng(5)
    q = robot.random_configuration(rng)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    hand = sum(model.inertias[i].mass * data.oMi[i].act(model.inertias[i].lever) for i in range(1, model.njoints))
    m = maps(robot, q)
    np.testing.assert_allclose(m.p_c, hand / mass, atol=1e-12)
    # neutral: base at the origin, arm straight along +x; link COMs (x, kg) read off the URDF:
    # link1 .775/3, link2 .85/3, link3 .95/2.5, link4 1.05/2.5, link5 1.15/2, link6 1.23/1.5,
    # link7 1.275/1, camera 1.29/.5 -> sum m x = 15.94 kg m, total 516 kg
    np.testing.assert_allclose(maps(robot, robot.neutral()).p_c, [15.94 / 516.0, 0.0, 0.0], atol=1e-12)
    # COM is not the base, and it moves when an arm joint slews
    assert np.linalg.norm(m.p_c - q[:3]) > 0.01
    q2 = q.copy()
    q2[8] += 0.5
    assert np.linalg.norm(maps(robot, q2).p_c - m.p_c) > 1e-3
    np.testing.assert_allclose(maps(robot, q2).Gamma[3:6], m.Gamma[3:6], atol=0)


def test_witnesses_collapse_together_as_the_elbow_straightens(robot: RobotModel) -> None:
    q = robot.neutral()
    # a generic pose with the wrist bent, so the stretch is the reach singularity alone (with the
    # wrist straight too, joints 3, 5 and 7 line up and a second singular value vanishes)
    q[7:] = [0.3, -0.5, 0.2, 0.8, 0.1, 0.6, 0.4]
    elbows = np.linspace(0.8, 0.0, 25)  # beyond ~0.9 rad another singular value is the smallest
    w = []
    for e in elbows:
        q[10] = e
        w.append(witnesses(maps(robot, q)))
    s_j, c_j, s_g, c_g = (np.array(col) for col in zip(*w, strict=True))
    assert np.all(np.diff(s_j) < 0) and np.all(np.diff(s_g) < 0)
    assert np.all(np.diff(c_j[:-1]) > 0) and np.all(np.diff(c_g[:-1]) > 0)
    assert s_j[0] > 0.04 and s_g[0] > 0.04
    assert s_j[-1] < 1e-12 and s_g[-1] < 1e-12 and c_j[-1] > 1e10 and c_g[-1] > 1e10
    # in lockstep: near the stretch both vanish linearly in the elbow angle, with similar slopes
    small = []
    for e in (1e-3, 1e-5):
        q[10] = e
        small.append(witnesses(maps(robot, q)))
    (sj3, _, sg3, _), (sj5, _, sg5, _) = small
    assert sj3 / sj5 == pytest.approx(100.0, rel=1e-3) and sg3 / sg5 == pytest.approx(100.0, rel=1e-3)
    assert 0.3 < sg5 / sj5 < 3.0
    # the hand-derived reason: at the stretch no joint moves the wrist centre p_w away from the
    # spherical shoulder p_s, so with u = (p_w - p_s)/|p_w - p_s| the twist functional
    # nu -> u . (v_e + omega x (p_w - p_e)) vanishes on every arm column of J_ee
    q[10] = 0.0
    m = maps(robot, q)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    p_w = data.oMi[robot.model.getJointId("joint6")].translation
    u = (p_w - m.reach_origin) / np.linalg.norm(p_w - m.reach_origin)
    null = np.concatenate([u, np.cross(p_w - m.ee_position, u)])
    np.testing.assert_allclose(null @ m.J_ee[:, 6:], 0.0, atol=1e-12)
    assert np.linalg.norm(m.ee_position - m.reach_origin) < 0.5  # bent wrist: camera off the line
    assert np.linalg.norm(p_w - m.reach_origin) == pytest.approx(0.4, abs=1e-12)  # fully stretched
    # why the witness is the arm block: with the base columns, base rotation hides the stretch
    assert np.linalg.svd(m.J_oplus, compute_uv=False)[-1] > 0.05


def test_bad_input_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(RobotError, match="URDF not found"):
        RobotModel(tmp_path / "missing.urdf", "free_flyer", "camera")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(RobotError, match=f"{bad}: not a readable XML file: .*line 1"):
        RobotModel(bad, "free_flyer", "camera")
    other = tmp_path / "other.urdf"
    other.write_text("<sdf version='1.6'/>")
    with pytest.raises(RobotError, match="root element is <sdf>"):
        RobotModel(other, "fixed", "camera")
    no_camera = tmp_path / "no_camera.urdf"
    no_camera.write_text(BREVE_URDF.read_text().replace('"camera"', '"lens"'))
    with pytest.raises(RobotError, match=r"no_camera\.urdf: no frame named 'camera' \(EE frame\)"):
        RobotModel(no_camera, "free_flyer", "camera")
    # the generic path takes the root and the EE frame from its arguments, never from breve
    with pytest.raises(RobotError, match="give the root"):
        RobotModel(BREVE_URDF)
    robot = breve()
    with pytest.raises(RobotError, match="shape"):
        maps(robot, np.zeros(7))
    q = robot.neutral()
    q[3:7] = 0.0
    with pytest.raises(RobotError, match="zero base quaternion"):
        maps(robot, q)


def test_random_configuration_and_integrate(robot: RobotModel) -> None:
    rng = np.random.default_rng(11)
    Q = np.array([robot.random_configuration(rng) for _ in range(200)])
    assert np.all(np.isfinite(Q))
    np.testing.assert_allclose(np.linalg.norm(Q[:, 3:7], axis=1), 1.0, atol=1e-12)
    assert np.all(Q[:, 7:] >= robot.arm_lower) and np.all(Q[:, 7:] <= robot.arm_upper)
    # reproducible from the generator alone
    np.testing.assert_array_equal(robot.random_configuration(np.random.default_rng(11)), Q[0])
    # integrate: a pure base-frame linear velocity moves the base along R v (not along v)
    v = np.zeros(13)
    v[0] = 1.0
    q1 = robot.integrate(Q[0], v, 0.1)
    np.testing.assert_allclose(q1[:3] - Q[0][:3], 0.1 * _rot(Q[0])[:, 0], atol=1e-12)
