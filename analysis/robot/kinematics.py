"""Pinocchio kinematics of the breve robot: p_c, Jacobians, J_oplus, Gamma, witnesses, inverses.

Conventions (Pinocchio's, kept everywhere):

- ``q`` (14): base position (world, 3), base quaternion stored ``x y z w`` (4), 7 arm angles.
- ``v`` (13): base linear velocity in the BASE frame (not d/dt of ``q[0:3]``), base angular
  velocity ``omega_b`` in the base frame, 7 joint rates. Integrate with :meth:`RobotModel.integrate`.
- Jacobians are world-aligned (``LOCAL_WORLD_ALIGNED`` at the camera frame origin), twist rows
  ``[linear; angular]``.

``p_c`` is the centre of mass of the whole system (base + arm), never the base position.

The two damped least-squares sites of the controller live here too: the three-tier inverse of
``J_oplus`` (:class:`DampedInverse`, :func:`damped_inverse`) with ``s / (s^2 + lambda^2)``
filter factors, and the Gamma velocity reconstruction (:func:`reconstruct_velocity`) with
``(Gamma^T Gamma + lambda I)``, where ``lambda`` has the units of ``s^2``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from analysis.errors import CheckinError
from analysis.robot.chain import ChainError, ChainSpec, chain_maps

#: The committed model: analysis/robot/urdf/breve.urdf.
DEFAULT_URDF = Path(__file__).resolve().parent / "urdf" / "breve.urdf"
CAMERA_FRAME = "camera"
SHOULDER_FRAME = "shoulder"
#: Finite base translation bounds (m) for :meth:`RobotModel.random_configuration`; the free
#: flyer's default limits are infinite and ``pin.randomConfiguration`` would return inf.
BASE_TRANSLATION_BOUND = 5.0

TIER_EXACT, TIER_TIKHONOV, TIER_HOLD = 0, 1, 2


class RobotError(CheckinError):
    """The robot model cannot be loaded, or a configuration / matrix has the wrong shape."""


class RobotModel:
    """The breve URDF loaded by Pinocchio with a free-flyer root, plus its working data.

    Cheap to create (under a millisecond): create one per process or thread; the ``data``
    buffer is overwritten by every call.

    Args:
        urdf_path: a URDF file; ``None`` loads the committed ``breve.urdf``.

    Raises:
        RobotError: the file is missing, does not parse, or lacks a ``camera`` or
            ``shoulder`` frame, or is not a 7-DOF arm on a free flyer.
    """

    def __init__(self, urdf_path: str | Path | None = None) -> None:
        path = Path(urdf_path) if urdf_path is not None else DEFAULT_URDF
        if not path.is_file():
            raise RobotError(f"{path}: URDF not found")
        # Parse the XML first: a clear line/column for broken files, and urdfdom (which prints
        # its own errors to stderr) only ever sees well-formed <robot> documents.
        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError) as err:
            raise RobotError(f"{path}: not a readable XML file: {err}") from err
        if root.tag != "robot":
            raise RobotError(f"{path}: not a URDF: the root element is <{root.tag}>, expected <robot>")
        try:
            model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
        except (ValueError, RuntimeError) as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise RobotError(f"{path}: cannot load URDF: {first}") from err
        if model.nq != 14 or model.nv != 13:
            raise RobotError(
                f"{path}: expected a free flyer with a 7-DOF arm (nq 14, nv 13), "
                f"got nq {model.nq}, nv {model.nv}"
            )
        for name in (CAMERA_FRAME, SHOULDER_FRAME):
            if not model.existFrame(name):
                raise RobotError(f"{path}: no frame named {name!r}")
        # Free-flyer translation limits are +-inf by default: bound them so that
        # randomConfiguration gives finite positions. Quaternion limits stay as they are.
        lower = model.lowerPositionLimit.copy()
        upper = model.upperPositionLimit.copy()
        lower[:3], upper[:3] = -BASE_TRANSLATION_BOUND, BASE_TRANSLATION_BOUND
        model.lowerPositionLimit, model.upperPositionLimit = lower, upper
        self.urdf_path: Path = path
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.nq: int = model.nq
        self.nv: int = model.nv
        self.n_arm: int = model.nv - 6
        self.camera_frame_id: int = model.getFrameId(CAMERA_FRAME)
        self.shoulder_frame_id: int = model.getFrameId(SHOULDER_FRAME)
        self.total_mass: float = float(pin.computeTotalMass(model))
        self.arm_lower: np.ndarray = model.lowerPositionLimit[7:].copy()
        self.arm_upper: np.ndarray = model.upperPositionLimit[7:].copy()

    def __reduce__(self) -> tuple[type[RobotModel], tuple[str]]:
        # Pickle by URDF path (a few hundred bytes, not the ~0.5 MB model) for process pools
        # and Dask workers; loading is sub-millisecond and re-applies the translation limits.
        return (type(self), (str(self.urdf_path),))

    @cached_property
    def chain(self) -> ChainSpec:
        """The model's constants for the vectorized batch kinematics (read once).

        Raises:
            RobotError: the URDF is not a free flyer carrying a serial revolute chain.
        """
        try:
            return ChainSpec.from_model(self.model, self.camera_frame_id, self.shoulder_frame_id)
        except ChainError as err:
            raise RobotError(f"{self.urdf_path}: {err}") from err

    def neutral(self) -> np.ndarray:
        """The neutral configuration: base at the origin, identity attitude, arm angles 0.

        Note: at zero arm angles the arm is straight (the reach singularity); see :meth:`home`
        for a well-conditioned starting pose.
        """
        return pin.neutral(self.model)

    def home(self) -> np.ndarray:
        """A well-conditioned pose: shoulder pitched, elbow and wrist bent (not in the contract,
        a convenience for missions and tests)."""
        q = self.neutral()
        q[7:] = [0.0, -0.6, 0.0, 1.4, 0.0, -0.8, 0.0]
        return q

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random configuration within the joint limits, drawn from ``rng``.

        The base position is uniform in +-BASE_TRANSLATION_BOUND, the attitude uniform on
        SO(3) (a normalized Gaussian 4-vector), each arm angle uniform within its limits.
        ``rng`` (not Pinocchio's global generator) makes the draw reproducible.
        """
        q = np.empty(self.nq)
        q[:3] = rng.uniform(-BASE_TRANSLATION_BOUND, BASE_TRANSLATION_BOUND, 3)
        quat = rng.standard_normal(4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(self.arm_lower, self.arm_upper)
        return q

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """``q (+) v dt`` on the configuration manifold (``pin.integrate``)."""
        return pin.integrate(self.model, _vector(q, self.nq, "q"), _vector(v, self.nv, "v") * dt)


@dataclass(frozen=True)
class Maps:
    """Everything one forward pass gives at one configuration (world-aligned, see module doc)."""

    p_c: np.ndarray  # (3,) system COM, world
    J_com: np.ndarray  # (3, 13)
    J_ee: np.ndarray  # (6, 13) camera frame, LOCAL_WORLD_ALIGNED, rows [linear; angular]
    J_oplus: np.ndarray  # (6, 13) J_ee with J_com subtracted from the linear rows
    Gamma: np.ndarray  # (12, 13) rows [v_c; omega_b; nu_e_oplus]
    ee_position: np.ndarray  # (3,)
    ee_rotation: np.ndarray  # (3, 3)
    shoulder_position: np.ndarray  # (3,)


def _vector(x: np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (n,):
        raise RobotError(f"{name} has shape {arr.shape}, expected ({n},)")
    return arr


def _configuration(q: np.ndarray, nq: int) -> np.ndarray:
    """A float copy of ``q`` with its base quaternion normalized (logged q drifts off unit norm).

    Raises:
        RobotError: wrong shape, non-finite entries, or a zero quaternion.
    """
    q = _vector(q, nq, "q").copy()
    if not np.all(np.isfinite(q)):
        raise RobotError(f"q has non-finite entries: {q.tolist()}")
    norm = np.linalg.norm(q[3:7])
    if norm < 1e-9:
        raise RobotError(f"q has a zero base quaternion: {q[3:7].tolist()}")
    q[3:7] /= norm
    return q


def gamma_from(J_com: np.ndarray, J_oplus: np.ndarray) -> np.ndarray:
    """Stack ``Gamma = [J_com; S_omega; J_oplus]``, ``S_omega`` selecting ``v[3:6]``.

    Works on one (3, nv) / (6, nv) pair or on stacks (..., 3, nv) / (..., 6, nv).
    """
    nv = J_com.shape[-1]
    select = np.zeros(J_com.shape[:-2] + (3, nv))
    select[..., [0, 1, 2], [3, 4, 5]] = 1.0
    return np.concatenate([J_com, select, J_oplus], axis=-2)


def maps(robot: RobotModel, q: np.ndarray) -> Maps:
    """p_c, J_com, J_ee, J_oplus and Gamma at ``q`` in one Pinocchio forward pass.

    ``jacobianCenterOfMass`` runs the forward kinematics and fills ``data.J`` (the joint
    Jacobians) as it goes, so the camera frame Jacobian follows from ``updateFramePlacements``
    + ``getFrameJacobian`` without a second pass.

    Args:
        robot: the model and its working data (``robot.data`` is overwritten).
        q: (14,) configuration; the quaternion is normalized first.

    Returns:
        The :class:`Maps` at ``q`` (fresh arrays, safe to keep).

    Raises:
        RobotError: ``q`` has the wrong shape, non-finite entries or a zero quaternion.
    """
    model, data = robot.model, robot.data
    q = _configuration(q, robot.nq)
    J_com = pin.jacobianCenterOfMass(model, data, q).copy()
    p_c = data.com[0].copy()
    pin.updateFramePlacements(model, data)
    J_ee = pin.getFrameJacobian(model, data, robot.camera_frame_id, pin.LOCAL_WORLD_ALIGNED).copy()
    J_oplus = J_ee.copy()
    J_oplus[:3] -= J_com
    cam = data.oMf[robot.camera_frame_id]
    return Maps(
        p_c=p_c,
        J_com=J_com,
        J_ee=J_ee,
        J_oplus=J_oplus,
        Gamma=gamma_from(J_com, J_oplus),
        ee_position=cam.translation.copy(),
        ee_rotation=cam.rotation.copy(),
        shoulder_position=data.oMf[robot.shoulder_frame_id].translation.copy(),
    )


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


#: Keys of :func:`batch_witnesses`' result.
BATCH_KEYS = ("p_c", "s_min_J", "cond_J", "s_min_G", "cond_G", "reach", "ee_position")


def batch_configurations(Q: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate a stack of logged configurations; normalize their quaternions.

    Args:
        Q: (N, nq) configurations.

    Returns:
        ``(Q_clean, ok)``: a float copy with unit quaternions, and the (N,) mask of rows that
        are finite with a non-zero quaternion (the others must come out NaN).

    Raises:
        RobotError: ``Q`` is not (N, nq).
    """
    arr = np.array(Q, dtype=float, copy=True)
    if arr.ndim != 2 or arr.shape[1] != nq:
        raise RobotError(f"configurations have shape {arr.shape}, expected (N, {nq})")
    norm = np.linalg.norm(arr[:, 3:7], axis=1)
    ok = np.all(np.isfinite(arr), axis=1) & (norm > 1e-9)
    arr[ok, 3:7] /= norm[ok, None]
    arr[~ok] = np.nan
    return arr, ok


def batch_svd_witnesses(J_arm: np.ndarray, Gamma: np.ndarray) -> dict[str, np.ndarray]:
    """Witnesses of stacks of undamped maps by batched SVD (``compute_uv=False``).

    Args:
        J_arm: (N, 6, 7) arm columns of J_oplus; Gamma: (N, 12, 13). Rows of NaN stay NaN.

    Returns:
        ``s_min_J``, ``cond_J``, ``s_min_G``, ``cond_G`` as (N,) arrays (cond inf at s_min 0).
    """
    out: dict[str, np.ndarray] = {}
    for name, A in (("J", J_arm), ("G", Gamma)):
        s_min = np.full(A.shape[0], np.nan)
        cond = np.full(A.shape[0], np.nan)
        ok = np.all(np.isfinite(A), axis=(1, 2))
        if ok.any():
            s = np.linalg.svd(A[ok], compute_uv=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = s[:, 0] / s[:, -1]
            s_min[ok] = s[:, -1]
            cond[ok] = np.where(s[:, -1] > 0.0, ratio, np.inf)
        out[f"s_min_{name}"], out[f"cond_{name}"] = s_min, cond
    return out


def _batch_maps_pinocchio(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """The reference: a per-sample Pinocchio loop (one forward pass per row) into preallocated stacks."""
    model, data = robot.model, robot.data
    n = Q.shape[0]
    p_c = np.full((n, 3), np.nan)
    Gamma = np.full((n, 12, robot.nv), np.nan)
    ee = np.full((n, 3), np.nan)
    sh = np.full((n, 3), np.nan)
    cam, shoulder, lwa = robot.camera_frame_id, robot.shoulder_frame_id, pin.LOCAL_WORLD_ALIGNED
    Gamma[:, 3:6, :] = 0.0
    Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
    for k in np.flatnonzero(np.all(np.isfinite(Q), axis=1)):
        J_com = pin.jacobianCenterOfMass(model, data, Q[k])
        pin.updateFramePlacements(model, data)
        G = Gamma[k]
        G[0:3] = J_com
        G[6:12] = pin.getFrameJacobian(model, data, cam, lwa)
        G[6:9] -= J_com
        p_c[k] = data.com[0]
        ee[k] = data.oMf[cam].translation
        sh[k] = data.oMf[shoulder].translation
    return {"p_c": p_c, "Gamma": Gamma, "ee_position": ee, "shoulder_position": sh}


def _batch_maps_numpy(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """The vectorized serial-chain forward kinematics (:mod:`analysis.robot.chain`)."""
    return chain_maps(robot.chain, Q)


#: How batch_witnesses computes the maps: "numpy" (vectorized, default) or "pinocchio" (reference).
BATCH_METHODS: dict[str, Callable[[RobotModel, np.ndarray], dict[str, np.ndarray]]] = {
    "numpy": _batch_maps_numpy,
    "pinocchio": _batch_maps_pinocchio,
}
#: Rows per chunk: bounds the (chunk, 12, 13) stacks to a few MB so they stay in cache.
BATCH_CHUNK = 4096


def batch_witnesses(
    robot: RobotModel, Q: np.ndarray, method: str = "numpy", chunk: int = BATCH_CHUNK
) -> dict[str, np.ndarray]:
    """Witnesses and COM for N logged configurations.

    The maps of each chunk of rows go into (chunk, 12, 13) stacks (the vectorized chain by
    default, or the per-sample Pinocchio loop with ``method="pinocchio"``; the two agree to
    ~1e-15), then one batched SVD per stack (``np.linalg.svd(..., compute_uv=False)`` on the
    6x7 arm block of J_oplus and on Gamma). Not ``eigvalsh`` of the Gram matrices, although it
    is ~1.6x faster: squaring the condition number costs a relative error ~eps * (s_max / s)^2,
    measured (bench/bench_witnesses.py) at ~3e-5 for s_min_J ~ 1e-6, ~5e-3 at 1e-7 and 25% at
    1e-8, which is where the reach-singularity verdicts are made.
    Rows of ``Q`` that are non-finite or have a zero quaternion give NaN in every output;
    quaternions are normalized first.

    Args:
        robot: the model.
        Q: (N, 14) configurations.
        method: a key of :data:`BATCH_METHODS`.
        chunk: rows per chunk (memory bound; does not change the results).

    Returns:
        ``{"p_c": (N,3), "s_min_J": (N,), "cond_J": (N,), "s_min_G": (N,), "cond_G": (N,),
        "reach": (N,), "ee_position": (N,3)}``; ``reach`` is the shoulder-to-camera distance.

    Raises:
        RobotError: ``Q`` is not (N, 14), or ``method`` is unknown.
    """
    if method not in BATCH_METHODS:
        raise RobotError(f"batch_witnesses: unknown method {method!r}; known: {sorted(BATCH_METHODS)}")
    Qc, _ = batch_configurations(Q, robot.nq)
    n = Qc.shape[0]
    out = {k: np.full((n, 3) if k in ("p_c", "ee_position") else (n,), np.nan) for k in BATCH_KEYS}
    for lo in range(0, n, max(int(chunk), 1)):
        hi = min(lo + max(int(chunk), 1), n)
        m = BATCH_METHODS[method](robot, Qc[lo:hi])
        w = batch_svd_witnesses(m["Gamma"][:, 6:12, 6:], m["Gamma"])
        for key, value in w.items():
            out[key][lo:hi] = value
        out["p_c"][lo:hi] = m["p_c"]
        out["ee_position"][lo:hi] = m["ee_position"]
        out["reach"][lo:hi] = np.linalg.norm(m["ee_position"] - m["shoulder_position"], axis=1)
    return out
