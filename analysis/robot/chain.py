"""Vectorized forward kinematics of a kinematic tree, over N configurations at once.

A Python loop over Pinocchio costs ~5-10 us per sample; for the 10^5-sample logs of a night of
runs the check-in computes p_c and the Jacobians with numpy over the whole batch instead: the
joint transforms come from the Pinocchio model's own placements, axes and inertias
(:meth:`ChainSpec.from_model`), and each joint is one batched product over N. Pinocchio stays
the reference (tests/robot/test_robot_chain.py and test_robot_generic.py hold the two to 1e-10).

Supported: a root that is fixed (the first link welded to the world) or a free flyer, then a
tree of revolute (bounded or continuous) and prismatic joints with any axis; fixed URDF joints
are already folded into the bodies and frames by Pinocchio. Any other joint (planar,
spherical, a free flyer below the root, ...) is refused with a :class:`ChainError` naming it.

Conventions are Pinocchio's: a free-flyer root has q = [p_b, quaternion x y z w, ...] and
v = [v_b (base frame), omega_b (base frame), ...]; a continuous joint has q = (cos, sin) and one
velocity; Jacobians are world-aligned at the frame origin (``LOCAL_WORLD_ALIGNED``), rows
[linear; angular]. Rotations act on stacks as ``R @ x[..., None]``.

The arithmetic for a free flyer carrying revolute joints is, operation for operation, the one
the breve model has always used, so its witnesses do not move by a single rounding.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from analysis.errors import CheckinError

#: Joint kinds of a :class:`ChainSpec`.
FREE_FLYER, REVOLUTE, REVOLUTE_UNBOUNDED, PRISMATIC = "free_flyer", "revolute", "revolute_unbounded", "prismatic"


class ChainError(CheckinError):
    """The Pinocchio model has a joint the vectorized kinematics does not handle."""


#: The kind of each supported joint type, by Pinocchio short name.
JOINT_KINDS: dict[str, str] = {
    "JointModelRX": REVOLUTE, "JointModelRY": REVOLUTE, "JointModelRZ": REVOLUTE,
    "JointModelRevoluteUnaligned": REVOLUTE,
    "JointModelRUBX": REVOLUTE_UNBOUNDED, "JointModelRUBY": REVOLUTE_UNBOUNDED, "JointModelRUBZ": REVOLUTE_UNBOUNDED,
    "JointModelRevoluteUnboundedUnaligned": REVOLUTE_UNBOUNDED,
    "JointModelPX": PRISMATIC, "JointModelPY": PRISMATIC, "JointModelPZ": PRISMATIC,
    "JointModelPrismaticUnaligned": PRISMATIC,
}
#: The local axis of the axis-aligned types (the others' comes from their motion subspace).
_ALIGNED_AXIS = {"X": 0, "Y": 1, "Z": 2}


def _local_axis(short: str, subspace: np.ndarray, kind: str) -> np.ndarray:
    """The unit axis of a joint in its own frame: the last letter of an aligned type's name,
    else the joint's motion subspace S (angular part for a revolute joint, linear for a
    prismatic one; Pinocchio exposes no axis for every unaligned type)."""
    letter = short[-1]
    if not short.endswith("Unaligned") and letter in _ALIGNED_AXIS:
        return np.eye(3)[_ALIGNED_AXIS[letter]].copy()
    S = np.asarray(subspace, dtype=float).reshape(6)
    axis = S[0:3] if kind == PRISMATIC else S[3:6]
    return axis / float(np.linalg.norm(axis))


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


def rotation_quaternions(R: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices -> (N, 4) unit quaternions x y z w with w >= 0.

    Shepperd's method: each row takes the branch of its largest diagonal term, so it is
    accurate for every rotation (no division by a small number).
    """
    n = R.shape[0]
    out = np.empty((n, 4))
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2], tr], axis=1)
    branch = np.argmax(diag, axis=1)
    for b in range(4):
        sel = branch == b
        if not sel.any():
            continue
        r = R[sel]
        if b == 3:
            s = 2.0 * np.sqrt(1.0 + tr[sel])
            out[sel] = np.stack([(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                 (r[:, 1, 0] - r[:, 0, 1]) / s, 0.25 * s], axis=1)
            continue
        i, j, k = b, (b + 1) % 3, (b + 2) % 3
        s = 2.0 * np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k])
        q = np.empty((r.shape[0], 4))
        q[:, i] = 0.25 * s
        q[:, j] = (r[:, j, i] + r[:, i, j]) / s
        q[:, k] = (r[:, k, i] + r[:, i, k]) / s
        q[:, 3] = (r[:, k, j] - r[:, j, k]) / s
        out[sel] = q
    out *= np.where(out[:, 3:4] < 0.0, -1.0, 1.0)
    return out


#: A frame: (joint index into the spec's joints, -1 for the world; rotation and position in
#: that joint's frame).
Frame = tuple[int, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class ChainSpec:
    """The constants of a kinematic tree, read once from a Pinocchio model.

    Joint ``k`` (0-based, Pinocchio's joint ``k + 1``) has kind ``kind[k]``, parent joint
    ``parent[k]`` (-1: the world), placement ``(joint_R0[k], joint_p0[k])`` in its parent's
    frame, local unit axis ``joint_axis[k]``, configuration index ``idx_q[k]`` and velocity
    index ``idx_v[k]``;
    its body (fixed links merged by Pinocchio) has mass ``mass[k]`` and COM ``lever[k]`` in the
    joint frame. ``ee`` is the end-effector frame, ``origin`` the point the reach is measured
    from (a frame, or the mount point of the first actuated joint that moves the EE), and
    ``support[k]`` says whether joint ``k`` moves the EE.
    """

    kind: tuple[str, ...]
    parent: tuple[int, ...]
    joint_R0: np.ndarray  # (n, 3, 3)
    joint_p0: np.ndarray  # (n, 3)
    joint_axis: np.ndarray  # (n, 3)
    idx_q: tuple[int, ...]
    idx_v: tuple[int, ...]
    mass: np.ndarray  # (n,)
    lever: np.ndarray  # (n, 3)
    ee: Frame
    origin: Frame
    origin_is_mount: bool  # origin is joint ``origin[0]``'s mount point (not a frame)
    support: tuple[bool, ...]
    nq: int
    nv: int

    @property
    def free_flyer(self) -> bool:
        """Whether the root is a free flyer (joint 0)."""
        return bool(self.kind) and self.kind[0] == FREE_FLYER

    @property
    def n_arm(self) -> int:
        """Velocity dimension below the root: nv - 6 for a free flyer, nv for a fixed root."""
        return self.nv - 6 if self.free_flyer else self.nv

    @property
    def _below_root(self) -> slice:
        return slice(1, None) if self.free_flyer else slice(0, None)

    @property
    def R0(self) -> np.ndarray:
        """Placements of the joints below the root (breve: the 7 arm joints), (n_joints, 3, 3)."""
        return self.joint_R0[self._below_root]

    @property
    def p0(self) -> np.ndarray:
        return self.joint_p0[self._below_root]

    @property
    def axis(self) -> np.ndarray:
        """Local axes of the joints below the root."""
        return self.joint_axis[self._below_root]

    @classmethod
    def from_model(cls, model: pin.Model, ee_frame_id: int, origin_frame_id: int | None = None) -> ChainSpec:
        """Read the tree's constants from ``model``.

        Args:
            model: a Pinocchio model (root fixed or a free flyer as joint 1).
            ee_frame_id: the end-effector frame.
            origin_frame_id: the frame the reach is measured from; ``None``: the mount point of
                the first actuated joint (not the free flyer) on the way from the root to the EE.

        Raises:
            ChainError: a joint of an unsupported type, or a free flyer below the root.
        """
        kinds, axes, R0, p0 = [], [], [], []
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))  # fills each joint's motion subspace
        for j in range(1, model.njoints):
            short = model.joints[j].shortname()
            if short == "JointModelFreeFlyer" and j == 1 and model.parents[j] == 0:
                kinds.append(FREE_FLYER)
                axes.append(np.zeros(3))
            elif short in JOINT_KINDS:
                kinds.append(JOINT_KINDS[short])
                axes.append(_local_axis(short, data.joints[j].S, JOINT_KINDS[short]))
            else:
                where = "below the root" if short == "JointModelFreeFlyer" else "of a type the vectorized kinematics lacks"
                raise ChainError(
                    f"model {model.name!r}: joint {model.names[j]!r} is {short} ({where}); supported: a fixed or "
                    "free-flyer root, then revolute, continuous and prismatic joints"
                )
            R0.append(model.jointPlacements[j].rotation.copy())
            p0.append(model.jointPlacements[j].translation.copy())

        def frame(fid: int) -> Frame:
            f = model.frames[fid]
            return int(f.parentJoint) - 1, f.placement.rotation.copy(), f.placement.translation.copy()

        ee = frame(ee_frame_id)
        ee_joint = ee[0] + 1
        support_ids = {int(j) for j in model.supports[ee_joint]} - {0}
        support = tuple(j + 1 in support_ids for j in range(model.njoints - 1))
        if origin_frame_id is not None:
            origin, is_mount = frame(origin_frame_id), False
        else:
            actuated = [j for j in sorted(support_ids) if kinds[j - 1] != FREE_FLYER]
            first = actuated[0] - 1 if actuated else -1
            origin, is_mount = (first, np.eye(3), np.zeros(3)), True
        n = model.njoints - 1
        return cls(
            kind=tuple(kinds),
            parent=tuple(int(model.parents[j]) - 1 for j in range(1, model.njoints)),
            joint_R0=np.array(R0).reshape(n, 3, 3),
            joint_p0=np.array(p0).reshape(n, 3),
            joint_axis=np.array(axes).reshape(n, 3),
            idx_q=tuple(int(model.idx_qs[j]) for j in range(1, model.njoints)),
            idx_v=tuple(int(model.idx_vs[j]) for j in range(1, model.njoints)),
            mass=np.array([model.inertias[j].mass for j in range(1, model.njoints)]),
            lever=np.array([model.inertias[j].lever for j in range(1, model.njoints)]).reshape(n, 3),
            ee=ee,
            origin=origin,
            origin_is_mount=is_mount,
            support=support,
            nq=int(model.nq),
            nv=int(model.nv),
        )


def _apply(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """R (N,3,3) times x (N,3) or a constant (3,), row by row."""
    if x.ndim == 1:
        return R @ x
    return (R @ x[:, :, None])[:, :, 0]


def _cross_const(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """a (3,) or (N,3) cross x (N,3)."""
    return np.cross(np.broadcast_to(a, x.shape), x)


def chain_maps(spec: ChainSpec, Q: np.ndarray) -> dict[str, np.ndarray]:
    """p_c, J_com, J_ee, the frame poses, and (free flyer) J_oplus and Gamma for every row of ``Q``.

    Args:
        spec: the tree's constants.
        Q: (N, nq) configurations, quaternions (and continuous joints' cos/sin pairs) of unit
            norm; rows of NaN give NaN.

    Returns:
        ``p_c`` (N,3), ``J_com`` (N,3,nv), ``J_ee`` (N,6,nv), ``ee_position`` (N,3),
        ``ee_rotation`` (N,3,3), ``reach_origin`` (N,3); with a free-flyer root also ``J_oplus`` (N,6,nv: J_ee with J_com subtracted from
        the linear rows) and ``Gamma`` (N,12,nv: rows v_c, omega_b, nu_e_oplus).
    """
    n, nv, nj = Q.shape[0], spec.nv, len(spec.kind)
    rots: list[np.ndarray] = []  # (N,3,3) world rotation of each joint frame
    poss: list[np.ndarray] = []  # (N,3) or (3,) world position of each joint frame
    mounts: list[np.ndarray] = []  # where the joint sits on its parent (its frame origin at q = 0)
    axes_w: list[np.ndarray] = []  # world axis (revolute, prismatic)
    eye = np.eye(3)
    for k in range(nj):
        kind, par, iq = spec.kind[k], spec.parent[k], spec.idx_q[k]
        R_par = rots[par] if par >= 0 else None
        p_par = poss[par] if par >= 0 else np.zeros(3)
        if kind == FREE_FLYER:
            R_q, p_q = quaternion_matrices(Q[:, iq + 3 : iq + 7]), Q[:, iq : iq + 3]
            identity = np.array_equal(spec.joint_R0[k], eye) and not spec.joint_p0[k].any()
            rots.append(R_q if identity else spec.joint_R0[k] @ R_q)
            poss.append(p_q if identity else spec.joint_p0[k] + _apply(np.broadcast_to(spec.joint_R0[k], R_q.shape), p_q))
            mounts.append(spec.joint_p0[k])
            axes_w.append(np.zeros(3))
            continue
        mount = p_par + (_apply(R_par, spec.joint_p0[k]) if R_par is not None else spec.joint_p0[k])
        mounts.append(mount)
        axes_w.append(_apply(R_par, spec.joint_R0[k] @ spec.joint_axis[k]) if R_par is not None else spec.joint_R0[k] @ spec.joint_axis[k])
        if kind == PRISMATIC:
            th = Q[:, iq]
            rots.append(R_par @ spec.joint_R0[k] if R_par is not None else np.broadcast_to(spec.joint_R0[k], (n, 3, 3)))
            poss.append(mount + th[:, None] * axes_w[-1])
            continue
        # Rodrigues about the local axis, folded into the constant placement: R0 exp(theta [a]x)
        K = _skew(spec.joint_axis[k])
        R0K, R0K2 = spec.joint_R0[k] @ K, spec.joint_R0[k] @ K @ K
        if kind == REVOLUTE:
            th = Q[:, iq]
            sin, one_minus_cos = np.sin(th), 1.0 - np.cos(th)
        else:  # continuous: q holds (cos, sin)
            sin, one_minus_cos = Q[:, iq + 1], 1.0 - Q[:, iq]
        local = spec.joint_R0[k] + sin[:, None, None] * R0K + one_minus_cos[:, None, None] * R0K2
        poss.append(mount)
        rots.append(R_par @ local if R_par is not None else local)

    def frame_pose(fr: Frame) -> tuple[np.ndarray, np.ndarray]:
        body, Rf, pf = fr
        if body < 0:
            return np.broadcast_to(Rf, (n, 3, 3)).copy(), np.broadcast_to(pf, (n, 3)).copy()
        return rots[body] @ Rf, np.broadcast_to(poss[body] + _apply(rots[body], pf), (n, 3))

    total = float(spec.mass.sum())
    weighted = np.stack(
        [np.broadcast_to(spec.mass[b] * (poss[b] + _apply(rots[b], spec.lever[b])), (n, 3)) for b in range(nj)], axis=1
    )
    # subtree sums of m_i c_i and m_i (the bodies each joint moves): children come after their
    # parent in Pinocchio's order, so one backward sweep accumulates them
    subtree = weighted.copy()
    subtree_mass = spec.mass.astype(float).copy()
    for k in range(nj - 1, -1, -1):
        par = spec.parent[k]
        if par >= 0:
            subtree[:, par] = subtree[:, k] + subtree[:, par]
            subtree_mass[par] = subtree_mass[k] + subtree_mass[par]
    p_c = weighted.sum(axis=1) / total if not spec.free_flyer else subtree[:, 0] / total

    R_e, p_e = frame_pose(spec.ee)
    if spec.origin_is_mount:
        body = spec.origin[0]
        p_o = np.broadcast_to(mounts[body] if body >= 0 else np.zeros(3), (n, 3)).copy()
    else:
        _, p_o = frame_pose(spec.origin)

    J_com = np.zeros((n, 3, nv))
    J_ee = np.zeros((n, 6, nv))
    for k in range(nj):
        kind, iv = spec.kind[k], spec.idx_v[k]
        if kind == FREE_FLYER:
            # the root moves every body rigidly: v_b in its own frame, omega_b about its origin
            R_b, p_b = rots[k], poss[k]
            J_com[:, :, iv : iv + 3] = R_b
            J_com[:, :, iv + 3 : iv + 6] = -_skew_stack(p_c - p_b) @ R_b
            if spec.support[k]:
                J_ee[:, 0:3, iv : iv + 3] = R_b
                J_ee[:, 0:3, iv + 3 : iv + 6] = -_skew_stack(p_e - p_b) @ R_b
                J_ee[:, 3:6, iv + 3 : iv + 6] = R_b
            continue
        a = axes_w[k]
        if kind == PRISMATIC:
            J_com[:, :, iv] = (subtree_mass[k] / total) * a
            if spec.support[k]:
                J_ee[:, 0:3, iv] = a
            continue
        p_j = poss[k]
        J_com[:, :, iv] = _cross_const(a, subtree[:, k] / total - (subtree_mass[k] / total) * p_j)
        if spec.support[k]:  # joints off the EE's path do not move it
            J_ee[:, 0:3, iv] = _cross_const(a, p_e - p_j)
            J_ee[:, 3:6, iv] = a
    out = {
        "p_c": p_c,
        "J_com": J_com,
        "J_ee": J_ee,
        "ee_position": p_e,
        "ee_rotation": R_e,
        "reach_origin": p_o,
    }
    if spec.free_flyer:
        J_oplus = J_ee.copy()
        J_oplus[:, 0:3] -= J_com
        Gamma = np.zeros((n, 12, nv))
        Gamma[:, 0:3] = J_com
        Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
        Gamma[:, 6:12] = J_oplus
        out["J_oplus"] = J_oplus
        out["Gamma"] = Gamma
    return out
