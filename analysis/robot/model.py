"""A robot model from any URDF: the root, the end-effector frame, the joints by name.

A model is configured by a :class:`RobotConfig` (URDF path, root ``fixed`` or ``free_flyer``,
EE frame name, optionally the joints taken from the logs, the others locked) and loaded by
Pinocchio into a :class:`RobotModel`. The demo's space robot is one such configuration
(``analysis.demo.robot.BREVE``); nothing here knows any robot's frames.

Configuration layout (Pinocchio's): with a free-flyer root ``q`` starts with the base position
(3) and quaternion (4, x y z w) and ``v`` with the base linear and angular velocity in the BASE
frame (6); then each joint in the model's order (depth first through the URDF tree): one entry
per revolute or prismatic joint, two (cos, sin) per continuous joint with one velocity.
"""
from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal, cast

import numpy as np
import pinocchio as pin

from analysis.errors import CheckinError
from analysis.robot.chain import (
    FREE_FLYER,
    JOINT_KINDS,
    PRISMATIC,
    REVOLUTE,
    REVOLUTE_UNBOUNDED,
    ChainError,
    ChainSpec,
)
from analysis.robot.urdf import UrdfError, read_urdf

Root = Literal["fixed", "free_flyer"]
#: The roots a model can have.
ROOTS: tuple[Root, ...] = ("fixed", "free_flyer")
#: Finite base translation bounds (m) for :meth:`RobotModel.random_configuration`; the free
#: flyer's default limits are infinite and ``pin.randomConfiguration`` would return inf.
BASE_TRANSLATION_BOUND = 5.0

#: Pinocchio joint short names -> the kind the rest of the package speaks of (the chain's, and
#: the free flyer's root).
_JOINT_KINDS = {**JOINT_KINDS, "JointModelFreeFlyer": FREE_FLYER}


class RobotError(CheckinError):
    """The robot model cannot be loaded, or a configuration / matrix has the wrong shape."""


def _nearest(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


@dataclass(frozen=True)
class RobotConfig:
    """Everything needed to load a robot model (hashable, picklable, a few hundred bytes).

    Args:
        urdf: the URDF file.
        root: ``"fixed"`` (the URDF's root link welded to the world) or ``"free_flyer"`` (a
            6-DOF floating base, q with position + x y z w quaternion).
        ee_frame: the end-effector frame: any link or joint name of the URDF.
        joints: the joints whose positions come from the logs; every other movable joint is
            locked (at ``locked``'s value, else 0). ``None``: all movable joints.
        locked: joint name -> position it is locked at (rad or m), a mapping or pairs.
        reach_origin: the frame ``reach`` is measured from; ``None``: the mount point of the
            first actuated joint between the root and the EE (see docs/robots.md).
        home: a well-conditioned pose, one position per joint in the model's order.
        name: a label for messages (default: the URDF's file name).
    """

    urdf: Path
    root: Root
    ee_frame: str
    joints: tuple[str, ...] | None = None
    locked: tuple[tuple[str, float], ...] = ()
    reach_origin: str | None = None
    home: tuple[float, ...] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "urdf", Path(self.urdf))
        if self.joints is not None:
            object.__setattr__(self, "joints", tuple(str(j) for j in self.joints))
        pairs = self.locked.items() if isinstance(self.locked, Mapping) else self.locked
        object.__setattr__(self, "locked", tuple((str(k), float(v)) for k, v in pairs))
        if self.home is not None:
            object.__setattr__(self, "home", tuple(float(x) for x in self.home))
        if not self.name:
            object.__setattr__(self, "name", self.urdf.stem)

    @classmethod
    def from_mapping(cls, data: Mapping[str, object], base_dir: str | Path = ".", source: str = "model") -> RobotConfig:
        """A config from a template's mapping ``{urdf, root, ee_frame, joints, locked, reach_origin}``.

        ``urdf`` is resolved against ``base_dir`` (the template's folder) when relative.

        Raises:
            RobotError: an unknown or missing key, or a value of the wrong type, named with
                ``source``.
        """
        allowed = {"urdf", "root", "ee_frame", "joints", "locked", "reach_origin", "home", "name"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise RobotError(f"{source}: unknown key {unknown[0]!r}{_nearest(unknown[0], allowed)}; valid: {sorted(allowed)}")
        for key in ("urdf", "root", "ee_frame"):
            if not isinstance(data.get(key), str):
                raise RobotError(f"{source}.{key}: required, a string")
        root = cast(str, data["root"])
        if root not in ROOTS:
            raise RobotError(f"{source}.root: {root!r} is not a root{_nearest(root, ROOTS)}; valid: {list(ROOTS)}")
        joints = data.get("joints")
        if joints is not None and (not isinstance(joints, list) or not all(isinstance(j, str) for j in joints)):
            raise RobotError(f"{source}.joints: expected a list of joint names")
        locked = data.get("locked", {})
        if not isinstance(locked, Mapping) or not all(
            isinstance(k, str) and isinstance(v, int | float) and not isinstance(v, bool) for k, v in locked.items()
        ):
            raise RobotError(f"{source}.locked: expected a mapping of joint name to a number")
        origin = data.get("reach_origin")
        if origin is not None and not isinstance(origin, str):
            raise RobotError(f"{source}.reach_origin: expected a frame name")
        home = data.get("home")
        if home is not None and (not isinstance(home, list) or not all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in home)):
            raise RobotError(f"{source}.home: expected a list of joint positions")
        urdf = Path(cast(str, data["urdf"]))
        return cls(
            urdf=urdf if urdf.is_absolute() else Path(base_dir) / urdf,
            root=root,
            ee_frame=cast(str, data["ee_frame"]),
            joints=None if joints is None else tuple(cast(list[str], joints)),
            locked=tuple((k, float(v)) for k, v in cast(Mapping[str, float], locked).items()),
            reach_origin=origin,
            home=None if home is None else tuple(float(x) for x in cast(list[float], home)),
            name=str(data.get("name", "")),
        )

    def load(self) -> RobotModel:
        """The :class:`RobotModel` of this config (see its Raises)."""
        return RobotModel.from_config(self)


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint of a model, in the model's order."""

    name: str
    kind: str  # revolute | revolute_unbounded | prismatic | the Pinocchio type of another joint
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    lower: float  # position limits (rad or m); -inf/inf for a continuous joint
    upper: float
    velocity: float  # velocity limit (rad/s or m/s), inf when the URDF gives none
    effort: float


def _read_urdf(path: Path) -> ET.Element:
    try:
        return read_urdf(path)
    except UrdfError as err:
        raise RobotError(str(err)) from err


def _lock_value(model: pin.Model, jid: int, value: float, path: Path) -> np.ndarray:
    """The q entries of joint ``jid`` at position ``value``."""
    short = model.joints[jid].shortname()
    kind = _JOINT_KINDS.get(short)
    if kind in (REVOLUTE, PRISMATIC):
        return np.array([value])
    if kind == REVOLUTE_UNBOUNDED:
        return np.array([math.cos(value), math.sin(value)])
    raise RobotError(f"{path}: joint {model.names[jid]!r} is {short}: it cannot be locked at one position")


class RobotModel:
    """A URDF loaded by Pinocchio with a given root and EE frame, plus its working data.

    Cheap to create (about a millisecond): create one per process or thread; the ``data``
    buffer is overwritten by every call.

    A robot names its URDF, root and EE frame: ``RobotModel("panda.urdf", "fixed",
    "panda_hand_tcp")`` or ``RobotConfig(...).load()``.

    Args:
        urdf_path: a URDF file.
        root: ``"fixed"`` or ``"free_flyer"``; required.
        ee_frame: the EE frame's name; required.
        joints, locked, reach_origin, home: see :class:`RobotConfig`.

    Raises:
        RobotError: the file is missing or does not parse; the root is unknown; the EE frame,
            the reach origin or a joint named in ``joints`` / ``locked`` is not in the model;
            a joint cannot be locked; ``home`` has the wrong length.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        root: Root | None = None,
        ee_frame: str | None = None,
        *,
        joints: Sequence[str] | None = None,
        locked: Mapping[str, float] | None = None,
        reach_origin: str | None = None,
        home: Sequence[float] | None = None,
    ) -> None:
        if root is None or ee_frame is None:
            raise RobotError(
                f"{urdf_path}: give the root ({' or '.join(repr(r) for r in ROOTS)}) and the end-effector frame"
            )
        config = RobotConfig(
            urdf=Path(urdf_path), root=root, ee_frame=ee_frame, joints=None if joints is None else tuple(joints),
            locked=tuple((locked or {}).items()), reach_origin=reach_origin,
            home=None if home is None else tuple(home),
        )
        self._load(config)

    @classmethod
    def from_config(cls, config: RobotConfig) -> RobotModel:
        """Load ``config`` (see the class's Raises)."""
        self = cls.__new__(cls)
        self._load(config)
        return self

    def _load(self, config: RobotConfig) -> None:
        path = config.urdf
        xml = _read_urdf(path)
        if config.root not in ROOTS:
            raise RobotError(f"{path}: unknown root {config.root!r}{_nearest(str(config.root), ROOTS)}; valid: {list(ROOTS)}")
        try:
            if config.root == "free_flyer":
                model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise RobotError(f"{path}: cannot load URDF: {first}") from err
        model = self._reduce(model, config, xml)
        self.config: RobotConfig = config
        self.urdf_path: Path = path
        self.name: str = config.name
        self.root: Root = config.root
        self.is_free_flyer: bool = config.root == "free_flyer"
        if self.is_free_flyer:
            # Free-flyer translation limits are +-inf by default: bound them so that
            # randomConfiguration gives finite positions. Quaternion limits stay as they are.
            lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
            lower[:3], upper[:3] = -BASE_TRANSLATION_BOUND, BASE_TRANSLATION_BOUND
            model.lowerPositionLimit, model.upperPositionLimit = lower, upper
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.nq: int = int(model.nq)
        self.nv: int = int(model.nv)
        #: entries of q (and v) before the first joint: 7 (6) for a free flyer, 0 for a fixed root
        self.root_nq: int = 7 if self.is_free_flyer else 0
        self.root_nv: int = 6 if self.is_free_flyer else 0
        self.n_arm: int = self.nv - self.root_nv
        self.joints: tuple[JointInfo, ...] = tuple(self._joint_info(j) for j in range(1, model.njoints)
                                                   if not (self.is_free_flyer and j == 1))
        self.joint_names: tuple[str, ...] = tuple(j.name for j in self.joints)
        self.ee_frame: str = config.ee_frame
        self.ee_frame_id: int = self._frame_id(config.ee_frame, "EE frame")
        self.reach_origin_frame_id: int | None = (
            None if config.reach_origin is None else self._frame_id(config.reach_origin, "reach origin frame")
        )
        #: Pinocchio joint whose mount point is the reach origin when no frame is named: the
        #: first actuated joint on the way from the root to the EE (0: none, the world origin)
        ee_joint = int(model.frames[self.ee_frame_id].parentJoint)
        actuated = [int(j) for j in model.supports[ee_joint] if int(j) >= (2 if self.is_free_flyer else 1)]
        self.reach_origin_joint_id: int = actuated[0] if actuated else 0
        self.total_mass: float = float(pin.computeTotalMass(model))
        self.arm_lower: np.ndarray = model.lowerPositionLimit[self.root_nq :].copy()
        self.arm_upper: np.ndarray = model.upperPositionLimit[self.root_nq :].copy()
        #: (start, stop) slices of q that hold unit vectors (the base quaternion, cos/sin pairs)
        self.unit_blocks: tuple[tuple[int, int], ...] = ((3, 7),) if self.is_free_flyer else ()
        self.unit_blocks += tuple((j.idx_q, j.idx_q + 2) for j in self.joints if j.kind == REVOLUTE_UNBOUNDED)
        if config.home is not None and len(config.home) != len(self.joints):
            raise RobotError(f"{path}: home has {len(config.home)} positions, the model has {len(self.joints)} joints")

    def _reduce(self, model: pin.Model, config: RobotConfig, xml: ET.Element) -> pin.Model:
        """Lock every joint not in ``config.joints`` (and every joint in ``config.locked``)."""
        path = config.urdf
        first = 2 if config.root == "free_flyer" else 1  # joint 1 is then the free flyer itself
        movable = [model.names[j] for j in range(first, model.njoints)]
        urdf_fixed = {j.get("name", "") for j in xml.iter("joint") if j.get("type") == "fixed"}

        def check(name: str, what: str) -> None:
            if name in movable:
                return
            if name in urdf_fixed:
                raise RobotError(f"{path}: {what} {name!r} is a fixed joint in the URDF (part of a link, not a joint)")
            raise RobotError(f"{path}: {what}: no joint named {name!r}{_nearest(name, movable)}; joints: {movable}")

        locked = dict(config.locked)
        for name in locked:
            check(name, "locked joint")
        if config.joints is not None:
            for name in config.joints:
                check(name, "joint")
                if name in locked:
                    raise RobotError(f"{path}: joint {name!r} is both in joints and locked")
            locked.update({name: 0.0 for name in movable if name not in config.joints and name not in locked})
        if not locked:
            return model
        q_ref = pin.neutral(model)
        ids = []
        for name, value in locked.items():
            jid = model.getJointId(name)
            iq, nq = model.idx_qs[jid], model.nqs[jid]
            q_ref[iq : iq + nq] = _lock_value(model, jid, value, path)
            ids.append(jid)
        return pin.buildReducedModel(model, sorted(ids), q_ref)

    def _joint_info(self, jid: int) -> JointInfo:
        m = self.model
        short = m.joints[jid].shortname()
        iq, nq, iv, nv = int(m.idx_qs[jid]), int(m.nqs[jid]), int(m.idx_vs[jid]), int(m.nvs[jid])
        kind = _JOINT_KINDS.get(short, short)
        if kind == REVOLUTE_UNBOUNDED:
            lower, upper = -math.inf, math.inf
        else:
            lower, upper = float(m.lowerPositionLimit[iq]), float(m.upperPositionLimit[iq])
        vel = float(m.velocityLimit[iv]) if nv else math.inf
        eff = float(m.effortLimit[iv]) if nv else math.inf
        return JointInfo(name=m.names[jid], kind=kind, idx_q=iq, nq=nq, idx_v=iv, nv=nv, lower=lower, upper=upper,
                         velocity=vel if vel > 0 else math.inf, effort=eff if eff > 0 else math.inf)

    def _frame_id(self, name: str, what: str) -> int:
        if not self.model.existFrame(name):
            frames = [f.name for f in self.model.frames]
            raise RobotError(f"{self.urdf_path}: no frame named {name!r} ({what}){_nearest(name, frames)}")
        return int(self.model.getFrameId(name))

    def __reduce__(self) -> tuple[object, tuple[RobotConfig]]:
        # Pickle by config (a few hundred bytes, not the ~0.5 MB model) for process pools and
        # Dask workers; loading is about a millisecond and re-applies the translation limits.
        return (RobotModel.from_config, (self.config,))

    @property
    def reach_origin_id(self) -> int:
        """The reach origin frame, which the config must name.

        Raises:
            RobotError: the config names no reach origin frame.
        """
        if self.reach_origin_frame_id is None:
            raise RobotError(f"{self.urdf_path}: the model's config names no reach origin frame")
        return self.reach_origin_frame_id

    @cached_property
    def chain(self) -> ChainSpec:
        """The model's constants for the vectorized batch kinematics (read once).

        Raises:
            RobotError: the model has a joint :mod:`analysis.robot.chain` does not handle.
        """
        try:
            return ChainSpec.from_model(self.model, self.ee_frame_id, self.reach_origin_frame_id)
        except ChainError as err:
            raise RobotError(f"{self.urdf_path}: {err}") from err

    @cached_property
    def chain_supported(self) -> bool:
        """Whether :attr:`chain` exists (else the batch witnesses use Pinocchio per sample)."""
        try:
            self.chain  # noqa: B018
        except RobotError:
            return False
        return True

    def joint(self, name: str) -> JointInfo:
        """The actuated joint called ``name``.

        Raises:
            RobotError: no such joint (the nearest name is suggested).
        """
        for j in self.joints:
            if j.name == name:
                return j
        raise RobotError(f"{self.urdf_path}: no joint named {name!r}{_nearest(name, self.joint_names)}; "
                         f"joints: {list(self.joint_names)}")

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration: base at the origin, identity attitude, joints 0.

        Zero joint angles may be a singular pose (a straight arm); :meth:`home` gives the
        config's well-conditioned starting pose when it names one.
        """
        return pin.neutral(self.model)

    def configuration(self, positions: Sequence[float] | np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """One q from joint positions (one per joint, model order; angles for continuous joints).

        Args:
            positions: joint positions in :attr:`joint_names` order.
            base: (7,) base position + x y z w quaternion of a free flyer (default the origin).

        Raises:
            RobotError: the wrong number of positions, or a base pose given to a fixed root.
        """
        pos = np.asarray(positions, dtype=float).reshape(-1)
        if pos.shape != (len(self.joints),):
            raise RobotError(f"{self.name}: {pos.size} joint positions for {len(self.joints)} joints")
        q = self.neutral()
        if base is not None:
            if not self.is_free_flyer:
                raise RobotError(f"{self.name}: a base pose was given, but the root is fixed")
            q[:7] = np.asarray(base, dtype=float).reshape(7)
        for j, x in zip(self.joints, pos, strict=True):
            q[j.idx_q : j.idx_q + j.nq] = (math.cos(x), math.sin(x)) if j.kind == REVOLUTE_UNBOUNDED else x
        return q

    def home(self) -> np.ndarray:
        """The config's well-conditioned pose; :meth:`neutral` when the config has none."""
        if self.config.home is None:
            return self.neutral()
        return self.configuration(self.config.home)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A uniformly random configuration within the joint limits, drawn from ``rng``.

        A free flyer's base position is uniform in +-BASE_TRANSLATION_BOUND, its attitude
        uniform on SO(3) (a normalized Gaussian 4-vector); each bounded joint is uniform within
        its limits, a continuous joint's angle uniform in [-pi, pi). ``rng`` (not Pinocchio's
        global generator) makes the draw reproducible.
        """
        q = np.empty(self.nq)
        if self.is_free_flyer:
            q[:3] = rng.uniform(-BASE_TRANSLATION_BOUND, BASE_TRANSLATION_BOUND, 3)
            quat = rng.standard_normal(4)
            q[3:7] = quat / np.linalg.norm(quat)
        if all(j.nq == 1 and math.isfinite(j.lower) and math.isfinite(j.upper) for j in self.joints):
            q[self.root_nq :] = rng.uniform(self.arm_lower, self.arm_upper)
            return q
        for j in self.joints:
            if j.kind == REVOLUTE_UNBOUNDED:
                th = rng.uniform(-math.pi, math.pi)
                q[j.idx_q : j.idx_q + 2] = (math.cos(th), math.sin(th))
            else:
                lo, hi = (j.lower, j.upper) if math.isfinite(j.lower) and math.isfinite(j.upper) else (-math.pi, math.pi)
                q[j.idx_q : j.idx_q + j.nq] = rng.uniform(lo, hi, j.nq)
        return q

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """``q (+) v dt`` on the configuration manifold (``pin.integrate``)."""
        return pin.integrate(self.model, vector(q, self.nq, "q"), vector(v, self.nv, "v") * dt)

    def __repr__(self) -> str:
        return (f"RobotModel({self.name!r}, root={self.root!r}, ee_frame={self.ee_frame!r}, "
                f"joints={len(self.joints)}, nq={self.nq}, nv={self.nv})")


def vector(x: np.ndarray, n: int, name: str) -> np.ndarray:
    """``x`` as a float (n,) array.

    Raises:
        RobotError: another shape.
    """
    arr = np.asarray(x, dtype=float)
    if arr.shape != (n,):
        raise RobotError(f"{name} has shape {arr.shape}, expected ({n},)")
    return arr


def reach_origin_position(robot: RobotModel, data: pin.Data) -> np.ndarray:
    """The reach origin after a forward pass into ``data`` (frames updated): the config's
    reach origin frame, else the mount point of :attr:`RobotModel.reach_origin_joint_id` on its
    parent (its origin at zero displacement; for a revolute joint, its origin)."""
    if robot.reach_origin_frame_id is not None:
        return data.oMf[robot.reach_origin_frame_id].translation.copy()
    jid = robot.reach_origin_joint_id
    if jid == 0:
        return np.zeros(3)
    model = robot.model
    return (data.oMi[model.parents[jid]] * model.jointPlacements[jid]).translation.copy()
