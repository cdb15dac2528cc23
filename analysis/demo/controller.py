"""The demo controller: PD task demands resolved through the two damped least-squares sites.

One step, at the measured configuration ``q``:

1. Task demands (velocity-level PD: feedforward plus a gain on the error):
   ``v_c* = v_c_ref + k_c (p_c_ref - p_c)`` (COM, world); ``omega_b* = k_b log(R_b^T R_ref)``
   (base attitude, base frame); ``v_e* = v_e_ref + k_p (p_e_ref - p_e)`` (EE position, world);
   with targeting ON ``omega_e* = k_o angle * axis`` turning the camera axis (+z) onto the line of
   sight to the target. The EE demand relative to the COM is
   ``nu_e_oplus* = [v_e* - v_c*, omega_e*]``.
2. Site 1, the three-tier ``J_oplus`` inverse (:class:`analysis.robot.DampedInverse` on the
   arm columns): the arm's share of the EE demand, ``qdot_J = J_arm^# (nu* - J_oplus,base
   [v_b*, omega_b*])``, and from it the EE demand the arm can realize with conditioning,
   ``nu_e_feasible = J_oplus,base [v_b*, omega_b*] + J_arm qdot_J``. In the exact tier that is
   ``nu*`` itself (``J_arm J_arm^+ = I``); below the soft floor the singular components are
   filtered by ``s^2 / (s^2 + lambda_J^2)``.
3. Site 2, the Gamma reconstruction (:func:`analysis.robot.reconstruct_velocity`):
   ``(A^T A + lambda_G I) v = A^T b`` with ``A = W Gamma``, ``b = W [v_c*, omega_b*,
   nu_e_feasible]``, ``lambda_G = max(damping, floor^2 - s_min(A)^2)``. With a weak EE weight
   the arm-driven singular values of ``A`` sit below the floor, so the floor decides how hard
   the arm chases an EE reference at or beyond its reach.

Targeting OFF sets the EE angular weight to zero: position only.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from analysis.demo.mission import Mission
from analysis.errors import CheckinError
from analysis.robot import DampedInverse, RobotError, RobotModel, maps, reconstruct_velocity


class ControllerError(CheckinError):
    """Controller parameters out of range (negative gains or weights, bad floors)."""


@dataclass(frozen=True)
class Gains:
    k_com: float
    k_att: float
    k_pos: float
    k_point: float
    w_com: float
    w_att: float
    w_pos: float
    w_point: float
    floor_g: float
    damping_g: float
    soft_j: float
    hard_j: float
    damping_j: float

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> Gains:
        """Read the ``controller.*`` keys.

        Raises:
            ControllerError: a negative gain, weight, floor or damping.
        """
        g = cls(
            k_com=float(p["controller.com.gain"]), k_att=float(p["controller.base.attitude.gain"]),
            k_pos=float(p["controller.ee.position.gain"]), k_point=float(p["controller.ee.pointing.gain"]),
            w_com=float(p["controller.com.weight"]), w_att=float(p["controller.base.attitude.weight"]),
            w_pos=float(p["controller.ee.position.weight"]), w_point=float(p["controller.ee.pointing.weight"]),
            floor_g=float(p["controller.base.gamma_regularization.floor"]),
            damping_g=float(p["controller.base.gamma_regularization.damping"]),
            soft_j=float(p["controller.j_oplus.soft_floor"]), hard_j=float(p["controller.j_oplus.hard_floor"]),
            damping_j=float(p["controller.j_oplus.damping"]),
        )
        for name, value in vars(g).items():
            if not (np.isfinite(value) and value >= 0):
                raise ControllerError(f"controller parameter {name} must be a finite number >= 0, got {value}")
        return g


@dataclass
class Command:
    """What one controller step decided, plus what it saw (for the logs)."""

    v_cmd: np.ndarray        # (13,)
    v_c_ref: np.ndarray      # demanded COM velocity (world)
    omega_b_ref: np.ndarray  # demanded base angular velocity (base frame)
    p_c_ref: np.ndarray
    p_e_ref: np.ndarray
    tier: int
    lambda_j: float
    lambda_g: float


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of ``R``."""
    return np.asarray(pin.log3(R))


def quat_to_rotation(quat_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for two 3-vectors (``np.cross`` costs ~30 us a call in its axis handling,
    a quarter of a simulation step)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def turn_towards(axis: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Rotation vector turning unit ``axis`` onto unit ``direction`` the short way."""
    cross = cross3(axis, direction)
    s = np.linalg.norm(cross)
    angle = np.arctan2(s, float(axis @ direction))
    if s < 1e-12:
        return np.zeros(3)
    return cross / s * angle


class Controller:
    """The two-site damped least-squares controller (module docstring), one per run."""

    def __init__(self, robot: RobotModel, mission: Mission, params: Mapping[str, Any]) -> None:
        self.robot = robot
        self.mission = mission
        self.g = Gains.from_params(params)
        try:
            self.j_inverse = DampedInverse(self.g.soft_j, self.g.hard_j, self.g.damping_j)
        except RobotError as err:
            raise ControllerError(f"controller.j_oplus: {err}") from None
        w_point = self.g.w_point if mission.targeting else 0.0
        self.weights = np.concatenate([np.full(3, self.g.w_com), np.full(3, self.g.w_att),
                                       np.full(3, self.g.w_pos), np.full(3, w_point)])
        self.R_ref = np.eye(3)

    def step(self, q: np.ndarray, t: float) -> Command:
        """One control step at the measured configuration ``q`` and time ``t``."""
        g, mis = self.g, self.mission
        m = maps(self.robot, q)
        R_b = quat_to_rotation(q[3:7])
        p_c_ref, v_c_ref = mis.com_ref(t)
        p_e_ref, v_e_ref = mis.ee_ref(t, self.R_ref)
        v_c = v_c_ref + g.k_com * (p_c_ref - m.p_c)
        omega_b = g.k_att * rotation_log(R_b.T @ self.R_ref)
        v_e = v_e_ref + g.k_pos * (p_e_ref - m.ee_position)
        omega_e = np.zeros(3)
        if mis.targeting:
            los = mis.target - m.ee_position
            omega_e = g.k_point * turn_towards(m.ee_rotation[:, 2], los / np.linalg.norm(los))
        nu = np.concatenate([v_e - v_c, omega_e])

        # Site 1: the arm's share of the EE demand through the three-tier J_oplus inverse.
        J_arm = m.J_oplus[:, 6:]
        v_b = R_b.T @ (v_c - m.J_com[:, 3:6] @ omega_b)
        nu_base = m.J_oplus[:, :6] @ np.concatenate([v_b, omega_b])
        J_pinv, tier, lam_j, _ = self.j_inverse(J_arm)
        nu_feasible = nu_base + J_arm @ (J_pinv @ (nu - nu_base))

        # Site 2: the damped, weighted Gamma reconstruction of the generalized velocity.
        y = np.concatenate([v_c, omega_b, nu_feasible])
        v_cmd, lam_g, _ = reconstruct_velocity(m.Gamma, y, g.floor_g, g.damping_g, self.weights)
        return Command(v_cmd=v_cmd, v_c_ref=v_c, omega_b_ref=omega_b, p_c_ref=p_c_ref, p_e_ref=p_e_ref,
                       tier=int(tier), lambda_j=float(lam_j), lambda_g=float(lam_g))
