"""Pinocchio kinematics of a robot model: p_c, the EE Jacobian, J_oplus, Gamma, witnesses, inverses.

Conventions (Pinocchio's, kept everywhere):

- ``q``: with a free-flyer root, base position (world, 3), base quaternion stored ``x y z w``
  (4), then the joints; with a fixed root, the joints only (see :mod:`analysis.robot.model`).
  For the breve robot q is 14 (7 arm angles) and v is 13.
- ``v``: a free flyer's base linear velocity in the BASE frame (not d/dt of ``q[0:3]``), base
  angular velocity ``omega_b`` in the base frame, then the joint rates. Integrate with
  :meth:`RobotModel.integrate`.
- Jacobians are world-aligned (``LOCAL_WORLD_ALIGNED`` at the EE frame origin), twist rows
  ``[linear; angular]``.

``p_c`` is the centre of mass of the whole system (base + arm), never the base position
(Pinocchio's: a fixed root's link, welded to the world, is not part of it).

Any root: :func:`ee_maps` (p_c, J_com, J_ee, the EE pose, the reach origin) and
:func:`task_jacobian` / :func:`jacobian_witnesses` (s_min_J, cond_J, manipulability). A
free-flyer root adds :func:`maps` (J_oplus and Gamma) and :func:`witnesses` (s_min_J on
J_oplus's arm columns, s_min_G on Gamma). Batches: :mod:`analysis.robot.batch`.

The two damped least-squares sites of the controller live here too: the three-tier inverse of
``J_oplus`` (:class:`DampedInverse`, :func:`damped_inverse`) with ``s / (s^2 + lambda^2)``
filter factors, and the Gamma velocity reconstruction (:func:`reconstruct_velocity`) with
``(Gamma^T Gamma + lambda I)``, where ``lambda`` has the units of ``s^2``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from analysis.robot.batch import (
    BATCH_CHUNK,
    BATCH_KEYS,
    BATCH_METHODS,
    FIXED_KEYS,
    TASK_ROWS,
    batch_svd_witnesses,
    batch_witnesses,
    witness_keys,
)
from analysis.robot.configuration import assemble_configuration, batch_configurations, joint_table
from analysis.robot.model import (
    BASE_TRANSLATION_BOUND,
    ROOTS,
    JointInfo,
    RobotConfig,
    RobotError,
    RobotModel,
    Root,
    reach_origin_position,
    vector,
)

TIER_EXACT, TIER_TIKHONOV, TIER_HOLD = 0, 1, 2

_vector = vector  # the old private name


@dataclass(frozen=True)
class EeMaps:
    """One forward pass at one configuration, any root (world-aligned, see module doc)."""

    p_c: np.ndarray  # (3,) system COM, world
    J_com: np.ndarray  # (3, nv)
    J_ee: np.ndarray  # (6, nv) EE frame, LOCAL_WORLD_ALIGNED, rows [linear; angular]
    ee_position: np.ndarray  # (3,)
    ee_rotation: np.ndarray  # (3, 3)
    reach_origin: np.ndarray  # (3,) the point reach is measured from


@dataclass(frozen=True)
class Maps:
    """One forward pass of a free-flyer model at one configuration (world-aligned, see module
    doc); nv = 6 + the arm's joints."""

    p_c: np.ndarray  # (3,) system COM, world
    J_com: np.ndarray  # (3, nv)
    J_ee: np.ndarray  # (6, nv) EE frame, LOCAL_WORLD_ALIGNED, rows [linear; angular]
    J_oplus: np.ndarray  # (6, nv) J_ee with J_com subtracted from the linear rows
    Gamma: np.ndarray  # (12, nv) rows [v_c; omega_b; nu_e_oplus]
    ee_position: np.ndarray  # (3,)
    ee_rotation: np.ndarray  # (3, 3)
    reach_origin: np.ndarray  # (3,) the point reach is measured from


def _configuration(q: np.ndarray, robot: RobotModel) -> np.ndarray:
    """A float copy of ``q`` with its unit blocks (base quaternion, cos/sin pairs) normalized
    (logged q drifts off unit norm).

    Raises:
        RobotError: wrong shape, non-finite entries, or a zero quaternion.
    """
    q = vector(q, robot.nq, "q").copy()
    if not np.all(np.isfinite(q)):
        raise RobotError(f"q has non-finite entries: {q.tolist()}")
    for lo, hi in robot.unit_blocks:
        norm = np.linalg.norm(q[lo:hi])
        if norm < 1e-9:
            what = "base quaternion" if (lo, hi) == (3, 7) and robot.is_free_flyer else f"(cos, sin) pair q[{lo}:{hi}]"
            raise RobotError(f"q has a zero {what}: {q[lo:hi].tolist()}")
        q[lo:hi] /= norm
    return q


def gamma_from(J_com: np.ndarray, J_oplus: np.ndarray) -> np.ndarray:
    """Stack ``Gamma = [J_com; S_omega; J_oplus]``, ``S_omega`` selecting ``v[3:6]``.

    Works on one (3, nv) / (6, nv) pair or on stacks (..., 3, nv) / (..., 6, nv).
    """
    nv = J_com.shape[-1]
    select = np.zeros(J_com.shape[:-2] + (3, nv))
    select[..., [0, 1, 2], [3, 4, 5]] = 1.0
    return np.concatenate([J_com, select, J_oplus], axis=-2)


def ee_maps(robot: RobotModel, q: np.ndarray) -> EeMaps:
    """p_c, J_com, J_ee, the EE pose and the reach origin at ``q``, any root, one Pinocchio pass.

    ``jacobianCenterOfMass`` runs the forward kinematics and fills ``data.J`` (the joint
    Jacobians) as it goes, so the EE frame Jacobian follows from ``updateFramePlacements`` +
    ``getFrameJacobian`` without a second pass.

    Args:
        robot: the model and its working data (``robot.data`` is overwritten).
        q: (nq,) configuration; unit blocks are normalized first.

    Raises:
        RobotError: ``q`` has the wrong shape, non-finite entries or a zero quaternion.
    """
    model, data = robot.model, robot.data
    q = _configuration(q, robot)
    J_com = pin.jacobianCenterOfMass(model, data, q).copy()
    p_c = data.com[0].copy()
    pin.updateFramePlacements(model, data)
    J_ee = pin.getFrameJacobian(model, data, robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED).copy()
    ee = data.oMf[robot.ee_frame_id]
    return EeMaps(p_c=p_c, J_com=J_com, J_ee=J_ee, ee_position=ee.translation.copy(), ee_rotation=ee.rotation.copy(),
                  reach_origin=reach_origin_position(robot, data))


def maps(robot: RobotModel, q: np.ndarray) -> Maps:
    """p_c, J_com, J_ee, J_oplus and Gamma at ``q`` (a free-flyer root) in one Pinocchio pass.

    Args:
        robot: a free-flyer model and its working data (``robot.data`` is overwritten).
        q: (nq,) configuration; the quaternion is normalized first.

    Returns:
        The :class:`Maps` at ``q`` (fresh arrays, safe to keep).

    Raises:
        RobotError: the root is fixed (J_oplus and Gamma need a free flyer: use
            :func:`ee_maps`); ``q`` has the wrong shape, non-finite entries or a zero quaternion.
    """
    if not robot.is_free_flyer:
        raise RobotError(f"maps: J_oplus and Gamma need a free-flyer root; {robot.name!r} is fixed (use ee_maps)")
    e = ee_maps(robot, q)
    J_oplus = e.J_ee.copy()
    J_oplus[:3] -= e.J_com
    return Maps(
        p_c=e.p_c,
        J_com=e.J_com,
        J_ee=e.J_ee,
        J_oplus=J_oplus,
        Gamma=gamma_from(e.J_com, J_oplus),
        ee_position=e.ee_position,
        ee_rotation=e.ee_rotation,
        reach_origin=e.reach_origin,
    )


def task_jacobian(
    robot: RobotModel, J_ee: np.ndarray, J_com: np.ndarray | None = None, rows: Literal["full", "position"] = "full"
) -> np.ndarray:
    """The matrix ``s_min_J`` is taken on, from one EE Jacobian (or a stack of them).

    - fixed root: ``J_ee`` itself, all joint columns (6 x n, or its 3 linear rows);
    - free-flyer root: the arm columns of the undamped ``J_oplus = J_ee - [J_com; 0]``
      (6 x n_arm, the block the controller inverts; see :func:`witnesses`), or its linear rows.

    Raises:
        RobotError: ``rows`` unknown, or a free flyer without ``J_com``.
    """
    if rows not in TASK_ROWS:
        raise RobotError(f"task_jacobian: rows must be one of {sorted(TASK_ROWS)}, got {rows!r}")
    sel = TASK_ROWS[rows]
    if not robot.is_free_flyer:
        return np.asarray(J_ee)[..., sel, :]
    if J_com is None:
        raise RobotError("task_jacobian: a free-flyer model needs J_com (J_oplus = J_ee - J_com on the linear rows)")
    J_oplus = np.array(J_ee, dtype=float, copy=True)
    J_oplus[..., 0:3, :] -= J_com
    return J_oplus[..., sel, robot.root_nv :]


def jacobian_witnesses(J: np.ndarray) -> tuple[float, float, float]:
    """``(s_min, cond, manipulability)`` of one Jacobian.

    ``manipulability`` is Yoshikawa's ``sqrt(det(J J^T))``, the product of the singular values
    (for a matrix with more rows than columns, of its min(m, n) singular values, i.e.
    ``sqrt(det(J^T J))``). A non-finite matrix gives NaN for all three.
    """
    A = np.asarray(J, dtype=float)
    if not np.all(np.isfinite(A)):
        return float("nan"), float("nan"), float("nan")
    s = np.linalg.svd(A, compute_uv=False)
    s_min, s_max = float(s[-1]), float(s[0])
    return s_min, (s_max / s_min if s_min > 0.0 else float("inf")), float(np.prod(s))


def _finite_matrix(A: np.ndarray, what: str) -> np.ndarray:
    arr = np.asarray(A, dtype=float)
    if arr.ndim != 2 or arr.size == 0:
        raise RobotError(f"{what}: expected a non-empty matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise RobotError(f"{what}: the {arr.shape[0]}x{arr.shape[1]} matrix has non-finite entries")
    return arr


def s_min_and_cond(A: np.ndarray) -> tuple[float, float]:
    """Smallest singular value of ``A`` and its condition number ``s_max / s_min``.

    Of the ``min(m, n)`` singular values; ``cond`` is ``inf`` when ``s_min`` is 0. A matrix
    with non-finite entries has no witness: ``(nan, nan)``, as in :func:`batch_witnesses`.
    """
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        return float("nan"), float("nan")
    s = np.linalg.svd(A, compute_uv=False)
    s_min, s_max = float(s[-1]), float(s[0])
    return s_min, (s_max / s_min if s_min > 0.0 else float("inf"))


def witnesses(m: Maps) -> tuple[float, float, float, float]:
    """The two distance-to-singularity witnesses: ``(s_min_J, cond_J, s_min_G, cond_G)``.

    - ``s_min_J`` is taken on the ARM COLUMNS of the undamped ``J_oplus`` (6x7,
      ``J_oplus[:, 6:]``): that is the block the controller inverts to command joint rates
      (the base attitude is a separate channel). The full 6x13 matrix would hide the arm's
      singularity: base rotation also turns the EE, so its three columns keep the 6x13 matrix
      at full rank when the arm stretches (s_min ~ 0.1 there for the breve arm while the arm
      block's is 0; its base-linear columns are identically zero and add nothing).
    - ``s_min_G`` is taken on the undamped 12x13 ``Gamma``: the map the velocity
      reconstruction inverts. Taking both on the raw maps makes them independent of the
      damping, so when they collapse together the singularity is physical, not an artefact of
      the regularization.
    """
    s_min_J, cond_J = s_min_and_cond(m.J_oplus[:, 6:])
    s_min_G, cond_G = s_min_and_cond(m.Gamma)
    return s_min_J, cond_J, s_min_G, cond_G


def tikhonov_pinv(J: np.ndarray, lam: float) -> np.ndarray:
    """Damped pseudo-inverse ``V diag(s / (s^2 + lam^2)) U^T`` (via the thin SVD of ``J``).

    With ``lam = 0`` it is the Moore-Penrose inverse, zero singular values mapping to 0.

    Raises:
        RobotError: ``J`` is not a finite matrix.
    """
    U, s, Vt = np.linalg.svd(_finite_matrix(J, "tikhonov_pinv"), full_matrices=False)
    denom = s * s + lam * lam
    factors = np.divide(s, denom, out=np.zeros_like(s), where=denom > 0.0)
    return (Vt.T * factors) @ U.T


def damped_inverse(
    J: np.ndarray,
    soft_floor: float,
    hard_floor: float,
    damping: float,
    last_good: np.ndarray | None = None,
    last_lambda: float = 0.0,
) -> tuple[np.ndarray, int, float, float]:
    """The three-tier damped inverse of ``J`` (stateless; :class:`DampedInverse` keeps the state).

    - tier 0 (``s_min > soft_floor``): exact Moore-Penrose inverse, lambda 0;
    - tier 1 (``hard_floor < s_min <= soft_floor``): Tikhonov with
      ``lambda = max(damping, soft_floor - s_min)``;
    - tier 2 (``s_min <= hard_floor``): ``last_good`` is returned as is, with ``last_lambda``
      (the lambda it was made with); the exact inverse (lambda 0) if there is none yet.

    Returns:
        ``(J_pinv, tier, lambda, s_min)``; ``J_pinv`` is read-only, so that a held inverse
        cannot be changed behind the holder's back.

    Raises:
        RobotError: ``J`` is not a finite matrix.
    """
    U, s, Vt = np.linalg.svd(_finite_matrix(J, "damped_inverse"), full_matrices=False)
    s_min = float(s[-1])
    if s_min > soft_floor:
        tier, lam = TIER_EXACT, 0.0
    elif s_min > hard_floor:
        tier, lam = TIER_TIKHONOV, max(damping, soft_floor - s_min)
    else:
        if last_good is not None:
            return last_good, TIER_HOLD, float(last_lambda), s_min
        tier, lam = TIER_HOLD, 0.0
    denom = s * s + lam * lam
    factors = np.divide(s, denom, out=np.zeros_like(s), where=denom > 0.0)
    J_pinv = (Vt.T * factors) @ U.T
    J_pinv.setflags(write=False)
    return J_pinv, tier, float(lam), s_min


@dataclass
class DampedInverse:
    """The controller's three-tier ``J_oplus`` inverse; its only state is the last good inverse.

    See :func:`damped_inverse` for the tiers. A tier-0 or tier-1 result becomes the "last good"
    inverse; a tier-2 call returns that very array (``is``-identical) and does not replace it.

    Raises:
        RobotError: the floors are not ``0 <= hard_floor < soft_floor`` or damping < 0.
    """

    soft_floor: float
    hard_floor: float
    damping: float
    last_good: np.ndarray | None = field(default=None, init=False, repr=False)
    last_lambda: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self) -> None:
        if not (0.0 <= self.hard_floor < self.soft_floor) or not self.damping >= 0.0:
            raise RobotError(
                "damped inverse: need 0 <= hard_floor < soft_floor and damping >= 0, got "
                f"soft_floor {self.soft_floor}, hard_floor {self.hard_floor}, damping {self.damping}"
            )

    def reset(self) -> None:
        """Forget the last good inverse (a new run)."""
        self.last_good, self.last_lambda = None, 0.0

    def __call__(self, J: np.ndarray) -> tuple[np.ndarray, int, float, float]:
        J_pinv, tier, lam, s_min = damped_inverse(
            J, self.soft_floor, self.hard_floor, self.damping, self.last_good, self.last_lambda
        )
        if tier != TIER_HOLD:
            self.last_good, self.last_lambda = J_pinv, lam
        return J_pinv, tier, lam, s_min


def reconstruct_velocity(
    Gamma: np.ndarray,
    y: np.ndarray,
    floor: float,
    damping: float,
    weights: np.ndarray | None = None,
) -> tuple[np.ndarray, float, float]:
    """Generalized velocity from the coordinated velocity: ``(A^T A + lambda I) v = A^T b``.

    ``A = W Gamma`` and ``b = W y`` with ``W = diag(weights)`` (identity when ``weights`` is
    None); ``lambda = max(damping, floor**2 - s_min_G**2)``, ``s_min_G`` the smallest singular
    value of ``A`` (of the undamped Gamma when unweighted). Solved through the SVD of ``A`` as
    ``V diag(s / (s^2 + lambda)) U^T b``, which equals the normal equations for lambda > 0 and
    is the minimum-norm least-squares solution at lambda = 0 (Gamma is 12x13, so
    ``Gamma^T Gamma`` is always singular).

    Returns:
        ``(v, lambda, s_min_G)``.

    Raises:
        RobotError: shapes do not match, Gamma or y is not finite, or a weight is negative or
            non-finite.
    """
    A = _finite_matrix(Gamma, "reconstruct_velocity: Gamma")
    b = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(b)):
        raise RobotError(f"reconstruct_velocity: y has non-finite entries: {b.tolist()}")
    if b.shape != (A.shape[0],):
        raise RobotError(f"reconstruct_velocity: Gamma {A.shape} and y {b.shape} do not match")
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        if w.shape != b.shape or not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise RobotError(
                f"reconstruct_velocity: weights must be {b.shape[0]} finite values >= 0, got {w.tolist()}"
            )
        A, b = A * w[:, None], b * w
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    s_min = float(s[-1])
    lam = max(float(damping), float(floor) ** 2 - s_min**2)
    denom = s * s + lam
    factors = np.divide(s, denom, out=np.zeros_like(s), where=denom > 0.0)
    return Vt.T @ (factors * (U.T @ b)), float(lam), s_min


__all__ = [
    "BASE_TRANSLATION_BOUND", "BATCH_CHUNK", "BATCH_KEYS", "BATCH_METHODS",
    "FIXED_KEYS", "ROOTS", "TASK_ROWS", "TIER_EXACT", "TIER_HOLD", "TIER_TIKHONOV",
    "DampedInverse", "EeMaps", "JointInfo", "Maps", "RobotConfig", "RobotError", "RobotModel", "Root",
    "assemble_configuration", "batch_configurations", "batch_svd_witnesses", "batch_witnesses", "damped_inverse",
    "ee_maps", "gamma_from", "jacobian_witnesses", "joint_table", "maps", "reconstruct_velocity", "s_min_and_cond",
    "task_jacobian", "tikhonov_pinv", "witness_keys", "witnesses",
]
