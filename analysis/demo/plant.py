"""The plant: velocity-level kinematics with rate limits, seeded disturbances and sensor noise.

Each step the commanded generalized velocity is clipped to the rate limits (base linear,
base angular, joint), a disturbance is added to the base twist (an Ornstein-Uhlenbeck
process: small, correlated, seeded), and the configuration is integrated on the manifold
(``RobotModel.integrate``); arm angles stay within the URDF limits. The controller sees the
configuration through :meth:`Plant.measure` (Gaussian noise on base position, attitude and
joints); the logs carry the true state.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from analysis.errors import CheckinError
from analysis.robot import RobotModel


class PlantError(CheckinError):
    """Plant parameters out of range (non-positive rate limits, negative noise)."""


class Plant:
    """Integrates commanded velocities; one per run, seeded.

    Args:
        robot: the model (for integration and joint limits).
        params: resolved parameters (``plant.*`` keys).
        dt: step, s.
        rng: the run's random generator (disturbance and noise draw from it).

    Raises:
        PlantError: a rate limit <= 0, a negative standard deviation or time constant.
    """

    def __init__(self, robot: RobotModel, params: Mapping[str, Any], dt: float, rng: np.random.Generator) -> None:
        self.robot, self.dt, self.rng = robot, dt, rng
        lim = [float(params[f"plant.rate_limits.{k}"]) for k in ("base_linear", "base_angular", "joint")]
        if not all(np.isfinite(lim)) or min(lim) <= 0:
            raise PlantError(f"plant.rate_limits must be positive and finite, got {lim}")
        self.limits = np.concatenate([np.full(3, lim[0]), np.full(3, lim[1]), np.full(robot.n_arm, lim[2])])
        self.dist_std = np.concatenate([np.full(3, float(params["plant.disturbance.linear_std"])),
                                        np.full(3, float(params["plant.disturbance.angular_std"]))])
        self.tau = float(params["plant.disturbance.tau"])
        self.noise = (float(params["plant.noise.position_std"]), float(params["plant.noise.attitude_std"]),
                      float(params["plant.noise.joint_std"]))
        values = [*self.dist_std, *self.noise, self.tau]
        if not all(np.isfinite(values)) or min(self.dist_std.min(), *self.noise) < 0 or self.tau <= 0:
            raise PlantError("plant.disturbance and plant.noise: standard deviations must be >= 0 and tau > 0")
        self.disturbance = np.zeros(6)

    def step(self, q: np.ndarray, v_cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply ``v_cmd`` for one step from ``q``.

        Returns:
            ``(q_next, v_applied)``: the new configuration and the velocity actually applied
            (clipped command plus disturbance).
        """
        a = np.exp(-self.dt / self.tau)
        self.disturbance = a * self.disturbance + np.sqrt(1 - a * a) * self.dist_std * self.rng.standard_normal(6)
        v = np.clip(v_cmd, -self.limits, self.limits)
        v[:6] += self.disturbance
        q_next = self.robot.integrate(q, v, self.dt)
        arm = np.clip(q_next[7:], self.robot.arm_lower, self.robot.arm_upper)
        v[6:] = np.where(arm != q_next[7:], (arm - q[7:]) / self.dt, v[6:])
        q_next[7:] = arm
        return q_next, v

    def measure(self, q: np.ndarray) -> np.ndarray:
        """The configuration as the controller's sensors report it."""
        pos_std, att_std, joint_std = self.noise
        qm = q.copy()
        qm[:3] += pos_std * self.rng.standard_normal(3)
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix() @ pin.exp3(att_std * self.rng.standard_normal(3))
        quat = pin.Quaternion(R)
        qm[3:7] = [quat.x, quat.y, quat.z, quat.w]
        qm[7:] += joint_std * self.rng.standard_normal(self.robot.n_arm)
        return qm
