"""Runs of the demo mission: controller + plant stepped at the log rate, every signal kept.

:func:`simulate_runs` flies several runs at once, in lockstep: the runs of a batch take each
control step together, their controller math done over numpy stacks (one stacked SVD per
damped site per step instead of one per run) while each run keeps its own seeded noise, its own
tiers and its own held inverse. :func:`simulate_run` is one run. A :class:`RunResult`'s arrays
are exactly what the MCAP writer logs (``analysis.demo.mcapio``), so tests can compare decoded
logs with them. Sample ``k`` is the true state at ``t_k = k / rate`` and the velocity applied
over ``[t_k, t_k+1)``; witnesses are computed on the undamped maps at the logged ``q``.

What a step needs and what it does not:

- the feedback loop (measure, kinematics at the measured q, both damped sites, integrate) runs
  step by step; Pinocchio gives the kinematics of each run (3 us a forward pass, where the
  vectorized chain of ``analysis.robot.chain`` costs ~0.6 ms a call at a handful of rows);
- the sensor noise and disturbance do not depend on the state: each run's normals are drawn up
  front, in the order the step-by-step simulator draws them, the attitude-noise rotations too;
- the references are functions of time only, computed for the whole pass at once;
- everything logged that does not feed back (COM, EE pose, camera and pointing angles, reach,
  both witnesses) is computed after the loop from the logged ``q``, over stacks.

The result equals the step-by-step reference (:mod:`analysis.demo.reference`) bit for bit,
``step_time`` excepted: it is the wall time of a lockstep step divided among its runs (the
controller and plant; the witnesses, computed after the loop, are not in it).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from analysis.demo.controller import (
    Controller,
    Kinematics,
    LockstepController,
    cross3_rows,
    dots,
    norms,
)
from analysis.demo.mission import Mission
from analysis.demo.plant import Plant
from analysis.demo.robot import breve
from analysis.robot import RobotModel, maps

#: name -> trailing shape of the per-step arrays a run records
SIGNALS: dict[str, tuple[int, ...]] = {
    "t": (), "q": (14,), "v": (13,), "v_cmd": (13,),
    "p_c": (3,), "p_c_ref": (3,), "v_c": (3,), "v_c_ref": (3,),
    "omega_b_ref": (3,), "pointing_angle": (), "z_b": (),
    "ee_position": (3,), "ee_orientation": (4,), "ee_position_ref": (3,),
    "camera_angle": (), "target_in_fov": (), "reach": (),
    "s_min_j": (), "cond_j": (), "s_min_g": (), "cond_g": (), "lambda_j": (), "lambda_g": (),
    "tier": (), "phase": (), "step_time": (),
}

#: The second word of every run's seed sequence ("brev"): seed s draws from SeedSequence([s, RNG_TAG]).
RNG_TAG = 0x62726576
#: At most this many runs fly in one lockstep batch (the demo's 45 runs on two cores: two batches, 23 + 22; more adds
#: nothing but memory and a coarser progress count).
LOCKSTEP_MAX_RUNS = 24
#: ... and at most this many run-steps (bounds a batch's arrays to ~200 MB for long missions).
LOCKSTEP_MAX_STEPS = 240_000
#: Steps per chunk of the after-the-loop observation (bounds its (chunk, 12, 13) stacks).
OBSERVE_CHUNK = 4096


def run_rng(seed: int) -> np.random.Generator:
    """The generator of run ``seed`` (disturbance and sensor noise draw from it)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), RNG_TAG]))


@dataclass
class RunResult:
    """Per-step arrays of one run (see :data:`SIGNALS`) and the mission they came from."""

    mission: Mission
    seed: int
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.arrays["t"])

    def operational(self) -> np.ndarray:
        """Boolean mask of the operational window."""
        return self.arrays["phase"] == 1


@dataclass
class _Run:
    """One run's set-up: its mission, controller and plant (which check the parameters), its
    random draws and its references for the whole pass."""

    mission: Mission
    controller: Controller
    plant: Plant
    seed: int
    normals: np.ndarray          # (n, 3 + 3 + n_arm + 6): position, attitude, joint noise; disturbance
    attitude_noise: np.ndarray   # (n, 3, 3) exp3 of the attitude noise
    refs: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # p_c_ref, v_c_ref, p_e_ref, v_e_ref (n, 3)
    q0: np.ndarray

    @classmethod
    def build(cls, robot: RobotModel, params: Mapping[str, Any], seed: int) -> _Run:
        """Raises MissionError, ControllerError, PlantError: parameters out of range."""
        mission = Mission.from_params(params)
        rng = run_rng(seed)
        controller = Controller(robot, mission, params)
        plant = Plant(robot, params, mission.dt, rng)
        n = mission.n_steps
        # Per step the step-by-step plant draws 3 + 3 + n_arm normals to measure, then 6 for the
        # disturbance; a Generator's normals are one stream, so one (n, 12 + n_arm) draw is the same numbers.
        normals = rng.standard_normal((n, 12 + robot.n_arm))
        _, att_std, _ = plant.noise
        att = att_std * normals[:, 3:6]
        attitude_noise = np.empty((n, 3, 3))
        for k in range(n):
            attitude_noise[k] = pin.exp3(att[k])
        t = np.arange(n) * mission.dt
        p_c_ref, v_c_ref = mission.com_refs(t)
        p_e_ref, v_e_ref = mission.ee_refs(t, controller.R_ref)
        q0 = robot.neutral()
        q0[:3] = mission.pass_start
        q0[7:] = mission.initial_arm
        q0[:3] -= maps(robot, q0).p_c - mission.pass_start      # start with the COM on its reference
        return cls(mission, controller, plant, int(seed), normals, attitude_noise, (p_c_ref, v_c_ref, p_e_ref, v_e_ref), q0)


def simulate_run(params: Mapping[str, Any], seed: int = 0, *, robot: RobotModel | None = None,
                 on_step: Callable[[int], None] | None = None) -> RunResult:
    """Fly the mission once with the resolved parameters ``params`` and seed ``seed``.

    Args:
        params: flat dotted parameters (a campaign's base config with a variant applied).
        seed: seeds the disturbance and sensor noise.
        robot: a model to reuse (one per process); a new one when None.
        on_step: called with the number of steps done, every 100 steps (progress bars).

    Returns:
        The run's arrays.

    Raises:
        MissionError, ControllerError, PlantError: parameters out of range.
    """
    return simulate_runs([(params, seed)], robot=robot, on_step=on_step)[0]


def simulate_runs(runs: Sequence[tuple[Mapping[str, Any], int]], *, robot: RobotModel | None = None,
                  on_step: Callable[[int], None] | None = None) -> list[RunResult]:
    """Fly several runs; runs with the same number of steps fly in lockstep batches.

    Each result is the run :func:`simulate_run` gives alone (its own seed, tiers, held inverse);
    batching changes nothing but the time it takes.

    Args:
        runs: ``(params, seed)`` pairs.
        robot: a model to reuse (one per process); a new one when None.
        on_step: called with the number of steps of the current batch done, every 100 steps.

    Returns:
        One result per run, in the order given.

    Raises:
        MissionError, ControllerError, PlantError: a run's parameters are out of range (checked
            for every run before any is flown).
    """
    robot = robot or breve()
    setups = [_Run.build(robot, params, seed) for params, seed in runs]
    by_length: dict[int, list[int]] = {}
    for i, s in enumerate(setups):
        by_length.setdefault(s.mission.n_steps, []).append(i)
    results: dict[int, RunResult] = {}
    for n, members in by_length.items():
        size = max(1, min(LOCKSTEP_MAX_RUNS, LOCKSTEP_MAX_STEPS // max(n, 1)))
        for lo in range(0, len(members), size):
            batch = members[lo:lo + size]
            for i, result in zip(batch, _fly(robot, [setups[i] for i in batch], on_step), strict=True):
                results[i] = result
    return [results[i] for i in range(len(setups))]


def _fly(robot: RobotModel, runs: list[_Run], on_step: Callable[[int], None] | None) -> list[RunResult]:
    """Step the runs of one batch (same number of steps) together, then observe each."""
    model, data = robot.model, robot.data
    cam, lwa = robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    b, n, n_arm = len(runs), runs[0].mission.n_steps, robot.n_arm
    ctl = LockstepController([r.controller for r in runs])
    R_ref = np.stack([r.controller.R_ref for r in runs])
    dt = np.array([r.mission.dt for r in runs])
    noise = np.array([r.plant.noise for r in runs])             # (b, 3): position, attitude, joint std
    limits = np.stack([r.plant.limits for r in runs])
    decay = np.array([np.exp(-r.mission.dt / r.plant.tau) for r in runs])
    drive = np.stack([np.sqrt(1 - a * a) * r.plant.dist_std for a, r in zip(decay, runs, strict=True)])
    normals = np.stack([r.normals for r in runs])               # (b, n, 12 + n_arm)
    position_noise = noise[:, 0, None, None] * normals[:, :, 0:3]
    joint_noise = noise[:, 2, None, None] * normals[:, :, 6:6 + n_arm]
    dist_normals = normals[:, :, 6 + n_arm:12 + n_arm]
    attitude_noise = np.stack([r.attitude_noise for r in runs])
    p_c_ref, v_c_ref, p_e_ref, v_e_ref = (np.stack([r.refs[i] for r in runs]) for i in range(4))

    log = {name: np.zeros((b, n, *SIGNALS[name])) for name in
           ("q", "v", "v_cmd", "v_c_ref", "omega_b_ref", "lambda_j", "lambda_g", "step_time")}
    tier = np.zeros((b, n), dtype=np.uint8)
    q = np.stack([r.q0 for r in runs])
    disturbance = np.zeros((b, 6))
    J_com, J_ee = np.empty((b, 3, robot.nv)), np.empty((b, 6, robot.nv))
    p_c, ee_position, ee_rotation = np.empty((b, 3)), np.empty((b, 3)), np.empty((b, 3, 3))
    R_b, attitude_log = np.empty((b, 3, 3)), np.empty((b, 3))
    Gamma = np.zeros((b, 12, robot.nv))
    Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
    R_true, q_next = np.empty((b, 3, 3)), np.empty_like(q)
    for r in range(b):
        R_true[r] = pin.Quaternion(q[r, 6], q[r, 3], q[r, 4], q[r, 5]).toRotationMatrix()

    for k in range(n):
        t0 = time.perf_counter()
        # The sensors: noise on position, attitude (a rotation after the true one) and joints.
        qm = q.copy()
        qm[:, :3] += position_noise[:, k]
        R_meas = R_true @ attitude_noise[:, k]
        for r in range(b):
            quat = pin.Quaternion(R_meas[r])
            qm[r, 3:7] = (quat.x, quat.y, quat.z, quat.w)
        qm[:, 7:] += joint_noise[:, k]
        qm[:, 3:7] /= norms(qm[:, 3:7])[:, None]               # maps() and the controller normalize
        # The kinematics at the measured configuration, one Pinocchio forward pass per run.
        for r in range(b):
            J_com[r] = pin.jacobianCenterOfMass(model, data, qm[r])
            p_c[r] = data.com[0]
            pin.updateFramePlacements(model, data)
            J_ee[r] = pin.getFrameJacobian(model, data, cam, lwa)
            frame = data.oMf[cam]
            ee_position[r], ee_rotation[r] = frame.translation, frame.rotation
            R_b[r] = pin.Quaternion(qm[r, 6], qm[r, 3], qm[r, 4], qm[r, 5]).toRotationMatrix()
            attitude_log[r] = pin.log3(R_b[r].T @ R_ref[r])
        J_oplus = J_ee.copy()
        J_oplus[:, :3] -= J_com
        Gamma[:, 0:3], Gamma[:, 6:12] = J_com, J_oplus
        kin = Kinematics(p_c=p_c, J_com=J_com, J_oplus=J_oplus, Gamma=Gamma, ee_position=ee_position,
                         ee_rotation=ee_rotation, R_b=R_b, attitude_log=attitude_log)
        cmd = ctl.step(kin, p_c_ref[:, k], v_c_ref[:, k], p_e_ref[:, k], v_e_ref[:, k])

        # The plant: rate limits, the disturbance on the base twist, integration, joint limits.
        disturbance = decay[:, None] * disturbance + drive * dist_normals[:, k]
        v = np.clip(cmd.v_cmd, -limits, limits)
        v[:, :6] += disturbance
        step = v * dt[:, None]
        for r in range(b):
            q_next[r] = pin.integrate(model, q[r], step[r])
            R_true[r] = pin.Quaternion(q_next[r, 6], q_next[r, 3], q_next[r, 4], q_next[r, 5]).toRotationMatrix()
        arm = np.clip(q_next[:, 7:], robot.arm_lower, robot.arm_upper)
        v[:, 6:] = np.where(arm != q_next[:, 7:], (arm - q[:, 7:]) / dt[:, None], v[:, 6:])
        q_next[:, 7:] = arm

        log["q"][:, k], log["v"][:, k], log["v_cmd"][:, k] = q, v, cmd.v_cmd
        log["v_c_ref"][:, k], log["omega_b_ref"][:, k] = cmd.v_c_ref, cmd.omega_b_ref
        log["lambda_j"][:, k], log["lambda_g"][:, k], tier[:, k] = cmd.lambda_j, cmd.lambda_g, cmd.tier
        q, q_next = q_next, q
        log["step_time"][:, k] = (time.perf_counter() - t0) / b
        if on_step is not None and (k + 1) % 100 == 0:
            on_step(k + 1)

    results = []
    for r, run in enumerate(runs):
        arrays = {name: log[name][r] for name in log}
        arrays.update(observe(robot, run.mission, arrays["q"], arrays["v"], run.controller.R_ref))
        t = np.arange(n) * run.mission.dt
        arrays.update(t=t, tier=tier[r], phase=run.mission.phase(t), p_c_ref=p_c_ref[r], ee_position_ref=p_e_ref[r])
        results.append(RunResult(mission=run.mission, seed=run.seed, arrays={k: arrays[k] for k in SIGNALS}))
    return results


def observe(robot: RobotModel, mission: Mission, q: np.ndarray, v: np.ndarray, R_ref: np.ndarray,
            chunk: int = OBSERVE_CHUNK) -> dict[str, np.ndarray]:
    """What the log carries about each logged (true) state and applied velocity, at once.

    COM and its velocity, EE pose, camera angle to the target and its field-of-view flag, base
    pointing angle and ``z_b``, reach, and both witnesses on the undamped maps (``s_min`` and
    condition number of the 6x7 arm block of J_oplus and of Gamma; NaN for a non-finite map).
    Pinocchio forward passes into stacks, then stacked SVDs (``compute_uv=False``), chunk by chunk.

    Args:
        q: (n, 14) configurations; v: (n, 13) applied velocities; R_ref: the base attitude reference.
    """
    n, nv = len(q), robot.nv
    model, data = robot.model, robot.data
    cam, shoulder, lwa = robot.ee_frame_id, robot.reach_origin_id, pin.LOCAL_WORLD_ALIGNED
    out: dict[str, np.ndarray] = {name: np.empty((n, *SIGNALS[name])) for name in
           ("p_c", "v_c", "ee_position", "ee_orientation", "camera_angle", "reach", "pointing_angle", "z_b",
            "s_min_j", "cond_j", "s_min_g", "cond_g")}
    base_axis_ref = np.broadcast_to(R_ref[:, 0], (min(chunk, n), 3))
    for lo in range(0, n, chunk):
        hi = min(lo + chunk, n)
        m = hi - lo
        qn = q[lo:hi].copy()
        qn[:, 3:7] /= norms(qn[:, 3:7])[:, None]
        J_com, Gamma = np.empty((m, 3, nv)), np.zeros((m, 12, nv))
        ee_rotation, R_b = np.empty((m, 3, 3)), np.empty((m, 3, 3))
        p_c, ee, sh, quat = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 4))
        for i in range(m):
            J_com[i] = pin.jacobianCenterOfMass(model, data, qn[i])
            p_c[i] = data.com[0]
            pin.updateFramePlacements(model, data)
            Gamma[i, 6:12] = pin.getFrameJacobian(model, data, cam, lwa)
            frame = data.oMf[cam]
            ee[i], ee_rotation[i] = frame.translation, frame.rotation
            sh[i] = data.oMf[shoulder].translation
            R_b[i] = pin.Quaternion(qn[i, 6], qn[i, 3], qn[i, 4], qn[i, 5]).toRotationMatrix()
            e = pin.Quaternion(ee_rotation[i])
            e.normalize()
            quat[i] = (e.x, e.y, e.z, e.w)
        Gamma[:, 0:3] = J_com
        Gamma[:, 6:9] -= J_com
        Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
        for name, A in (("j", Gamma[:, 6:12, 6:]), ("g", Gamma)):
            s_min, cond = np.full(m, np.nan), np.full(m, np.nan)
            ok = np.isfinite(A).all(axis=(1, 2))
            if ok.any():
                s = np.linalg.svd(A[ok], compute_uv=False)
                with np.errstate(divide="ignore", invalid="ignore"):
                    cond[ok] = np.where(s[:, -1] > 0.0, s[:, 0] / s[:, -1], np.inf)
                s_min[ok] = s[:, -1]
            out[f"s_min_{name}"][lo:hi], out[f"cond_{name}"][lo:hi] = s_min, cond
        los = mission.target - ee
        axis = ee_rotation[:, :, 2]
        point = np.arctan2(norms(cross3_rows(R_b[:, :, 0], base_axis_ref[:m])), dots(R_b[:, :, 0], base_axis_ref[:m]))
        out["p_c"][lo:hi], out["ee_position"][lo:hi], out["ee_orientation"][lo:hi] = p_c, ee, quat
        out["v_c"][lo:hi] = (J_com @ v[lo:hi, :, None])[:, :, 0]
        out["camera_angle"][lo:hi] = np.arctan2(norms(cross3_rows(axis, los)), dots(axis, los))
        out["pointing_angle"][lo:hi], out["z_b"][lo:hi] = point, 1.0 - np.cos(point)
        out["reach"][lo:hi] = norms(ee - sh)
    out["target_in_fov"] = out["camera_angle"] <= mission.half_fov
    return out
