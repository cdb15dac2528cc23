"""Long sweeps (``-m heavy``): the fast tests' checks over many more configurations."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from analysis.robot import RobotModel, batch_witnesses, chain_maps, maps

pytestmark = pytest.mark.heavy


def test_chain_matches_pinocchio_on_many_configurations(robot: RobotModel) -> None:
    rng = np.random.default_rng(41)
    Q = np.array([robot.random_configuration(rng) for _ in range(5000)])
    got = chain_maps(robot.chain, Q)
    worst = 0.0
    for i, q in enumerate(Q):
        m = maps(robot, q)
        worst = max(worst, float(np.abs(got["Gamma"][i] - m.Gamma).max()), float(np.abs(got["p_c"][i] - m.p_c).max()))
    assert worst < 1e-10


def test_gamma_finite_differences_on_many_configurations(robot: RobotModel) -> None:
    rng = np.random.default_rng(42)
    h = 1e-6
    data = robot.model.createData()
    for _ in range(300):
        q = robot.random_configuration(rng)
        v = rng.standard_normal(13)
        y = maps(robot, q).Gamma @ v
        poses = []
        for sign in (1.0, -1.0):
            qs = robot.integrate(q, v, sign * h)
            p_c = pin.centerOfMass(robot.model, data, qs).copy()
            pin.framesForwardKinematics(robot.model, data, qs)
            cam = data.oMf[robot.ee_frame_id]
            R_b = data.oMi[1].rotation.copy()
            poses.append((p_c, cam.translation.copy(), cam.rotation.copy(), R_b))
        (cp, ep, Rep, Rbp), (cm, em, Rem, Rbm) = poses
        v_c = (cp - cm) / (2 * h)
        # world rotation vector to the base frame: R(q-) = R(q) exp(-h [omega_b]x) leaves omega_b fixed
        omega_b = Rbm.T @ pin.log3(Rbp @ Rbm.T) / (2 * h)
        fd = np.concatenate([v_c, omega_b, (ep - em) / (2 * h) - v_c, pin.log3(Rep @ Rem.T) / (2 * h)])
        assert np.linalg.norm(y - fd) <= 1e-7 * np.linalg.norm(fd)


def test_batch_witnesses_large_batch_matches_reference(robot: RobotModel) -> None:
    rng = np.random.default_rng(43)
    Q = np.array([robot.random_configuration(rng) for _ in range(20000)])
    a = batch_witnesses(robot, Q)
    b = batch_witnesses(robot, Q, method="pinocchio")
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-12, err_msg=key)


@pytest.mark.parametrize("root", ["fixed", "free_flyer"])
def test_many_random_trees_match_pinocchio(tmp_path, root: str) -> None:
    from test_robot_generic import _pinocchio_reference, random_urdf

    worst = 0.0
    for seed in range(40):
        rng = np.random.default_rng(5000 + seed)
        text, ee = random_urdf(rng, n_links=int(rng.integers(7, 13)))
        path = tmp_path / f"r{seed}.urdf"
        path.write_text(text)
        robot = RobotModel(path, root, ee)
        Q = np.array([robot.random_configuration(rng) for _ in range(200)])
        got, ref = chain_maps(robot.chain, Q), _pinocchio_reference(robot, Q)
        for key, ref_key in (("p_c", "p_c"), ("J_ee", "J_ee"), ("J_com", "J_com"), ("ee_position", "ee_position")):
            worst = max(worst, float(np.abs(got[key] - ref[ref_key]).max()))
    assert worst < 1e-10
