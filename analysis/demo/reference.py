"""The step-by-step simulator: one run, one Python-level step at a time (the reference).

This is the demo simulator as it was first written, kept as the executable specification of a
run: :class:`~analysis.demo.controller.Controller`, :class:`~analysis.demo.plant.Plant` and
:func:`analysis.robot.maps` called once per step, witnesses included. The simulator the
campaign uses (:func:`analysis.demo.simulate.simulate_runs`) flies several runs in lockstep
over numpy stacks and must reproduce this one bit for bit (tests/demo/test_demo_lockstep.py);
only ``step_time`` (wall time) differs.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from analysis.demo.controller import Controller, cross3, quat_to_rotation
from analysis.demo.mission import Mission
from analysis.demo.plant import Plant
from analysis.demo.robot import breve
from analysis.demo.simulate import SIGNALS, RunResult, run_rng
from analysis.robot import RobotModel, maps, witnesses


def _rotation_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``x y z w`` of a rotation matrix."""
    quat = pin.Quaternion(R)
    quat.normalize()
    return np.array([quat.x, quat.y, quat.z, quat.w])


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors (robust near 0 and pi)."""
    return float(np.arctan2(np.linalg.norm(cross3(a, b)), float(a @ b)))


def simulate_run_stepwise(params: Mapping[str, Any], seed: int = 0, *, robot: RobotModel | None = None,
                          on_step: Callable[[int], None] | None = None) -> RunResult:
    """Fly the mission once, step by step (see the module docstring).

    Args:
        params: flat dotted parameters (a campaign's base config with a variant applied).
        seed: seeds the disturbance and sensor noise.
        robot: a model to reuse (one per process); a new one when None.
        on_step: called with the number of steps done, every 100 steps.

    Returns:
        The run's arrays.

    Raises:
        MissionError, ControllerError, PlantError: parameters out of range.
    """
    robot = robot or breve()
    mission = Mission.from_params(params)
    rng = run_rng(seed)
    controller = Controller(robot, mission, params)
    plant = Plant(robot, params, mission.dt, rng)
    n = mission.n_steps
    out = {name: np.zeros((n, *shape)) for name, shape in SIGNALS.items()}

    q = robot.neutral()
    q[:3] = mission.pass_start
    q[7:] = mission.initial_arm
    q[:3] -= maps(robot, q).p_c - mission.pass_start      # start with the COM on its reference
    base_axis_ref = controller.R_ref[:, 0]
    for k in range(n):
        t0 = time.perf_counter()
        t = k * mission.dt
        cmd = controller.step(plant.measure(q), t)
        q_next, v = plant.step(q, cmd.v_cmd)
        m = maps(robot, q)
        s_j, c_j, s_g, c_g = witnesses(m)
        R_b = quat_to_rotation(q[3:7])
        los = mission.target - m.ee_position
        cam = _angle(m.ee_rotation[:, 2], los)
        point = _angle(R_b[:, 0], base_axis_ref)
        row = {
            "t": t, "q": q, "v": v, "v_cmd": cmd.v_cmd,
            "p_c": m.p_c, "p_c_ref": cmd.p_c_ref, "v_c": m.J_com @ v, "v_c_ref": cmd.v_c_ref,
            "omega_b_ref": cmd.omega_b_ref, "pointing_angle": point, "z_b": 1.0 - np.cos(point),
            "ee_position": m.ee_position, "ee_orientation": _rotation_to_quat(m.ee_rotation),
            "ee_position_ref": cmd.p_e_ref, "camera_angle": cam, "target_in_fov": cam <= mission.half_fov,
            "reach": np.linalg.norm(m.ee_position - m.reach_origin),
            "s_min_j": s_j, "cond_j": c_j, "s_min_g": s_g, "cond_g": c_g,
            "lambda_j": cmd.lambda_j, "lambda_g": cmd.lambda_g, "tier": cmd.tier,
            "phase": mission.phase(t),
        }
        for name, value in row.items():
            out[name][k] = value
        q = q_next
        out["step_time"][k] = time.perf_counter() - t0
        if on_step is not None and (k + 1) % 100 == 0:
            on_step(k + 1)
    out["tier"] = out["tier"].astype(np.uint8)
    out["phase"] = out["phase"].astype(np.uint8)
    out["target_in_fov"] = out["target_in_fov"].astype(bool)
    return RunResult(mission=mission, seed=int(seed), arrays=out)
