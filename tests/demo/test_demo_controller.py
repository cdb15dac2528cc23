"""Mission references, the controller's two damped sites, and the plant, against hand math."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.demo.controller import Controller, ControllerError, cross3, turn_towards
from analysis.demo.mission import APPROACH, OPERATIONAL, RETREAT, Mission, MissionError
from analysis.demo.plant import Plant, PlantError
from analysis.demo.robot import breve
from analysis.robot import RobotModel, maps


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return breve()


@pytest.fixture()
def params(demo_campaign):
    return dict(demo_campaign.params("incumbent"))


def test_phases_split_the_duration(params):
    m = Mission.from_params(params)
    t = m.times()
    ph = m.phase(t)
    assert ph[0] == APPROACH and ph[-1] == RETREAT
    assert np.mean(ph == OPERATIONAL) == pytest.approx(1 - params["mission.phases.approach"] - params["mission.phases.retreat"], abs=1 / len(t))
    assert np.all(np.diff(ph.astype(int)) >= 0)


def test_references_are_continuous_and_velocities_are_their_derivatives(params):
    m = Mission.from_params(params)
    R = np.eye(3)
    ts = np.linspace(0, m.duration, 4001)[:-1]
    h = 1e-6
    for f in (m.com_ref, lambda t: m.ee_ref(t, R)):
        p = np.array([f(t)[0] for t in ts])
        v = np.array([f(t)[1] for t in ts])
        assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) < 0.01   # no jumps at phase changes
        # over the whole pass, integrating the velocity reference gives back the position reference
        travelled = np.cumsum((v[1:] + v[:-1]) / 2 * np.diff(ts)[:, None], axis=0)
        np.testing.assert_allclose(p[1:] - p[0], travelled, atol=2e-3)
        for t in (0.3 * m.duration, m.t_operational + 1.0, m.t_retreat + 1.0, 0.95 * m.duration):
            fd = (f(t + h)[0] - f(t - h)[0]) / (2 * h)
            np.testing.assert_allclose(f(t)[1], fd, atol=1e-6)
    assert np.allclose(m.com_ref(0.0)[0], params["mission.pass_start"])
    assert np.allclose(m.com_ref(m.duration)[0], params["mission.pass_end"])
    # the camera station is held in the world over the operational phase
    station = m.ee_ref(m.t_operational, R)[0]
    assert np.allclose(m.ee_ref(0.5 * (m.t_operational + m.t_retreat), R)[0], station)


def test_bad_mission_parameters(params):
    with pytest.raises(MissionError, match="mission.phases"):
        Mission.from_params({**params, "mission.phases.approach": 0.7, "mission.phases.retreat": 0.4})
    with pytest.raises(MissionError, match="mission.target: expected 3"):
        Mission.from_params({**params, "mission.target": [1.0, 2.0]})


unit = st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array).filter(lambda x: np.linalg.norm(x) > 0.1).map(lambda x: x / np.linalg.norm(x))


@settings(max_examples=50, deadline=None)
@given(unit, unit)
def test_cross3_is_numpy_cross(a, b):
    np.testing.assert_allclose(cross3(a, b), np.cross(a, b), atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(unit, unit)
def test_turn_towards_rotates_axis_onto_direction(a, b):
    w = turn_towards(a, b)
    if np.linalg.norm(np.cross(a, b)) > 1e-6:
        np.testing.assert_allclose(pin.exp3(w) @ a, b, atol=1e-9)
        assert np.linalg.norm(w) == pytest.approx(np.arccos(np.clip(a @ b, -1, 1)), abs=1e-9)


def test_controller_step_is_the_weighted_damped_solve(robot, params):
    mission = Mission.from_params(params)
    ctl = Controller(robot, mission, params)
    q = robot.neutral()
    q[7:] = mission.initial_arm
    q[:3] = [0.02, -0.9, 0.01]
    t = 2.0
    cmd = ctl.step(q, t)
    m = maps(robot, q)
    k = lambda name: params[name]  # noqa: E731
    p_c_ref, v_c_ref = mission.com_ref(t)
    p_e_ref, v_e_ref = mission.ee_ref(t, np.eye(3))
    v_c = v_c_ref + k("controller.com.gain") * (p_c_ref - m.p_c)
    v_e = v_e_ref + k("controller.ee.position.gain") * (p_e_ref - m.ee_position)
    z = m.ee_rotation[:, 2]
    d = (mission.target - m.ee_position) / np.linalg.norm(mission.target - m.ee_position)
    axis = np.cross(z, d) / np.linalg.norm(np.cross(z, d))
    omega_e = k("controller.ee.pointing.gain") * np.arccos(z @ d) * axis
    # identity attitude: no base demand; well-conditioned arm: J_oplus inverse is exact (tier 0)
    assert cmd.tier == 0 and cmd.lambda_j == 0.0
    y = np.concatenate([v_c, np.zeros(3), v_e - v_c, omega_e])
    w = np.repeat([k("controller.com.weight"), k("controller.base.attitude.weight"),
                   k("controller.ee.position.weight"), k("controller.ee.pointing.weight")], 3)
    A, b = m.Gamma * w[:, None], y * w
    s_min = np.linalg.svd(A, compute_uv=False)[-1]
    lam = max(k("controller.base.gamma_regularization.damping"), k("controller.base.gamma_regularization.floor") ** 2 - s_min**2)
    v = np.linalg.solve(A.T @ A + lam * np.eye(13), A.T @ b)
    assert cmd.lambda_g == pytest.approx(lam, rel=1e-12)
    np.testing.assert_allclose(cmd.v_cmd, v, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(cmd.v_c_ref, v_c)


def test_targeting_off_drops_the_pointing_rows(robot, params):
    off = {**params, "mission.targeting": False}
    ctl = Controller(robot, Mission.from_params(off), off)
    assert np.all(ctl.weights[9:] == 0) and np.all(ctl.weights[6:9] == params["controller.ee.position.weight"])


def test_lower_onset_floor_damps_less(robot, params):
    q = robot.neutral()
    q[7:] = params["mission.initial_arm"]
    low = {**params, "controller.base.gamma_regularization.floor": 0.02}
    c_hi = Controller(robot, Mission.from_params(params), params).step(q, 1.0)
    c_lo = Controller(robot, Mission.from_params(low), low).step(q, 1.0)
    assert c_lo.lambda_g < c_hi.lambda_g
    assert np.linalg.norm(c_lo.v_cmd) > np.linalg.norm(c_hi.v_cmd)


def test_bad_controller_parameters(robot, params):
    with pytest.raises(ControllerError, match="floor_g must be a finite number >= 0"):
        Controller(robot, Mission.from_params(params), {**params, "controller.base.gamma_regularization.floor": -1.0})
    with pytest.raises(ControllerError, match="controller.j_oplus"):
        Controller(robot, Mission.from_params(params), {**params, "controller.j_oplus.hard_floor": 1.0})


def test_plant_clips_to_rate_limits_and_joint_limits(robot, params):
    quiet = {**params, "plant.disturbance.linear_std": 0.0, "plant.disturbance.angular_std": 0.0}
    plant = Plant(robot, quiet, 0.02, np.random.default_rng(0))
    q = robot.neutral()
    q[7:] = robot.arm_upper - 0.001
    v_cmd = np.full(13, 10.0)
    q_next, v = plant.step(q, v_cmd)
    limits = [params["plant.rate_limits.base_linear"]] * 3 + [params["plant.rate_limits.base_angular"]] * 3
    np.testing.assert_allclose(v[:6], limits)
    np.testing.assert_allclose(q_next[7:], robot.arm_upper)        # stopped at the joint limits
    np.testing.assert_allclose(v[6:], 0.001 / 0.02)                 # and the applied rate says so
    np.testing.assert_allclose(q_next, pin.integrate(robot.model, q, v * 0.02))
    with pytest.raises(PlantError, match="rate_limits must be positive"):
        Plant(robot, {**params, "plant.rate_limits.joint": 0.0}, 0.02, np.random.default_rng(0))


def test_plant_measurement_noise_is_seeded_and_small(robot, params):
    q = robot.home()
    a = Plant(robot, params, 0.02, np.random.default_rng(3)).measure(q)
    b = Plant(robot, params, 0.02, np.random.default_rng(3)).measure(q)
    np.testing.assert_array_equal(a, b)
    assert 0 < np.max(np.abs(a[7:] - q[7:])) < 10 * params["plant.noise.joint_std"]
    assert np.linalg.norm(a[3:7]) == pytest.approx(1.0)
