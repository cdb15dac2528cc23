"""Vectorized forward kinematics of a free-flyer + serial revolute chain, over N configurations.

A Python loop over Pinocchio costs ~10 us per sample; for the 10^5-sample logs of a night of
runs the check-in computes p_c and the Jacobians with numpy over the whole batch instead: the
joint transforms come from the Pinocchio model's own placements, axes and inertias
(:meth:`ChainSpec.from_model`), and each joint is one batched product over N. Pinocchio stays
the reference (tests/robot/test_robot_chain.py holds the two to 1e-10).

Conventions are Pinocchio's: q = [p_b, quaternion x y z w, arm angles], v = [v_b (base frame),
omega_b (base frame), arm rates]; Jacobians world-aligned at the frame origin, rows
[linear; angular]. Rotations act on stacks as ``R @ x[..., None]``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from analysis.errors import CheckinError


class ChainError(CheckinError):
    """The Pinocchio model is not a free flyer carrying a serial chain of revolute joints."""


#: Local unit axis of each supported revolute joint type, by Pinocchio short name.
_AXES: dict[str, Callable[[object], np.ndarray]] = {
    "JointModelRX": lambda j: np.array([1.0, 0.0, 0.0]),
    "JointModelRY": lambda j: np.array([0.0, 1.0, 0.0]),
    "JointModelRZ": lambda j: np.array([0.0, 0.0, 1.0]),
    "JointModelRevoluteUnaligned": lambda j: np.asarray(j.axis, dtype=float) / np.linalg.norm(j.axis),
}


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _skew_stack(x: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3, 3) cross-product matrices."""
    out = np.zeros(x.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -x[..., 2], x[..., 1]
    out[..., 1, 0], out[..., 1, 2] = x[..., 2], -x[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -x[..., 1], x[..., 0]
    return out


def quaternion_matrices(quat: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions stored x y z w -> (N, 3, 3) rotation matrices."""
    x, y, z, w = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    R = np.empty((quat.shape[0], 3, 3))
    R[:, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[:, 0, 1] = 2.0 * (x * y - z * w)
    R[:, 0, 2] = 2.0 * (x * z + y * w)
    R[:, 1, 0] = 2.0 * (x * y + z * w)
    R[:, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[:, 1, 2] = 2.0 * (y * z - x * w)
    R[:, 2, 0] = 2.0 * (x * z - y * w)
    R[:, 2, 1] = 2.0 * (y * z + x * w)
    R[:, 2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


@dataclass(frozen=True)
class ChainSpec:
    """The constants of the chain, read once from a Pinocchio model.

    Joint ``k`` of the arm (0-based) has placement ``(R0[k], p0[k])`` in its parent joint's frame
    and local axis ``axis[k]``; body 0 is the base (the free flyer), body ``k + 1`` the link of
    arm joint ``k``, with mass ``mass[b]`` and COM ``lever[b]`` in its joint frame (fixed links
    merged by Pinocchio). A frame is ``(body, R, p)`` in its body's joint frame.
    """

    R0: np.ndarray  # (n, 3, 3)
    p0: np.ndarray  # (n, 3)
    axis: np.ndarray  # (n, 3)
    mass: np.ndarray  # (n + 1,)
    lever: np.ndarray  # (n + 1, 3)
    camera: tuple[int, np.ndarray, np.ndarray]
    shoulder: tuple[int, np.ndarray, np.ndarray]

    @property
    def n_arm(self) -> int:
        return int(self.axis.shape[0])

    @classmethod
    def from_model(cls, model: pin.Model, camera_frame_id: int, shoulder_frame_id: int) -> ChainSpec:
        """Read the chain's constants from ``model``.

        Raises:
            ChainError: joint 1 is not a free flyer, a later joint is not revolute (of a
                supported kind) or is not the child of the joint before it.
        """
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ChainError(f"model {model.name!r}: joint 1 must be a free flyer")
        R0, p0, axes = [], [], []
        for j in range(2, model.njoints):
            joint = model.joints[j]
            kind = joint.shortname()
            if kind not in _AXES:
                raise ChainError(f"model {model.name!r}: joint {model.names[j]!r} is {kind}, not a revolute joint")
            if model.parents[j] != j - 1:
                raise ChainError(
                    f"model {model.name!r}: joint {model.names[j]!r} does not follow joint {j - 1}: not a serial chain"
                )
            R0.append(model.jointPlacements[j].rotation.copy())
            p0.append(model.jointPlacements[j].translation.copy())
            axes.append(_AXES[kind](joint))
        bodies = range(1, model.njoints)

        def frame(fid: int) -> tuple[int, np.ndarray, np.ndarray]:
            f = model.frames[fid]
            return int(f.parentJoint) - 1, f.placement.rotation.copy(), f.placement.translation.copy()

        return cls(
            R0=np.array(R0),
            p0=np.array(p0),
            axis=np.array(axes),
            mass=np.array([model.inertias[b].mass for b in bodies]),
            lever=np.array([model.inertias[b].lever for b in bodies]),
            camera=frame(camera_frame_id),
            shoulder=frame(shoulder_frame_id),
        )


def _apply(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """R (N,3,3) times x (N,3) or a constant (3,), row by row."""
    if x.ndim == 1:
        return R @ x
    return (R @ x[:, :, None])[:, :, 0]


def chain_maps(spec: ChainSpec, Q: np.ndarray) -> dict[str, np.ndarray]:
    """p_c, J_com, J_ee, J_oplus, Gamma and the frame poses for every row of ``Q`` at once.

    Args:
        spec: the chain constants.
        Q: (N, 7 + n_arm) configurations with unit quaternions (rows of NaN give NaN).

    Returns:
        ``p_c`` (N,3), ``J_com`` (N,3,nv), ``J_ee`` (N,6,nv), ``J_oplus`` (N,6,nv),
        ``Gamma`` (N,12,nv), ``ee_position`` (N,3), ``ee_rotation`` (N,3,3),
        ``shoulder_position`` (N,3), with nv = 6 + n_arm.
    """
    n, n_arm = Q.shape[0], spec.n_arm
    nv = 6 + n_arm
    R_b = quaternion_matrices(Q[:, 3:7])
    p_b = Q[:, 0:3]
    rots, poss, axes_w = [R_b], [p_b], []
    for k in range(n_arm):
        # Rodrigues about the local axis, folded into the constant placement: R0 exp(theta [a]x)
        K = _skew(spec.axis[k])
        R0K, R0K2 = spec.R0[k] @ K, spec.R0[k] @ K @ K
        th = Q[:, 7 + k]
        local = spec.R0[k] + np.sin(th)[:, None, None] * R0K + (1.0 - np.cos(th))[:, None, None] * R0K2
        R_parent, p_parent = rots[-1], poss[-1]
        poss.append(p_parent + _apply(R_parent, spec.p0[k]))
        rots.append(R_parent @ local)
        axes_w.append(_apply(R_parent, spec.R0[k] @ spec.axis[k]))  # the axis is fixed by its own rotation

    total = float(spec.mass.sum())
    weighted = np.stack([spec.mass[b] * (poss[b] + _apply(rots[b], spec.lever[b])) for b in range(n_arm + 1)], axis=1)
    # subtree sums of m_i c_i over bodies k+1..n (the bodies arm joint k moves)
    subtree = np.cumsum(weighted[:, ::-1], axis=1)[:, ::-1]
    subtree_mass = np.cumsum(spec.mass[::-1])[::-1]
    p_c = subtree[:, 0] / total

    def frame_pose(fr: tuple[int, np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        body, Rf, pf = fr
        return rots[body] @ Rf, poss[body] + _apply(rots[body], pf)

    R_e, p_e = frame_pose(spec.camera)
    _, p_s = frame_pose(spec.shoulder)
    cam_body = spec.camera[0]

    J_com = np.zeros((n, 3, nv))
    J_ee = np.zeros((n, 6, nv))
    J_com[:, :, 0:3] = R_b
    J_com[:, :, 3:6] = -_skew_stack(p_c - p_b) @ R_b
    J_ee[:, 0:3, 0:3] = R_b
    J_ee[:, 0:3, 3:6] = -_skew_stack(p_e - p_b) @ R_b
    J_ee[:, 3:6, 3:6] = R_b
    for k in range(n_arm):
        a, p_j = axes_w[k], poss[k + 1]
        J_com[:, :, 6 + k] = np.cross(a, subtree[:, k + 1] / total - (subtree_mass[k + 1] / total) * p_j)
        if k + 1 <= cam_body:  # joints past the camera's body do not move it
            J_ee[:, 0:3, 6 + k] = np.cross(a, p_e - p_j)
            J_ee[:, 3:6, 6 + k] = a
    J_oplus = J_ee.copy()
    J_oplus[:, 0:3] -= J_com
    Gamma = np.zeros((n, 12, nv))
    Gamma[:, 0:3] = J_com
    Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
    Gamma[:, 6:12] = J_oplus
    return {
        "p_c": p_c,
        "J_com": J_com,
        "J_ee": J_ee,
        "J_oplus": J_oplus,
        "Gamma": Gamma,
        "ee_position": p_e,
        "ee_rotation": R_e,
        "shoulder_position": p_s,
    }
