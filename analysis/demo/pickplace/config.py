"""The pick-and-place campaign file: robot, base parameters, variants as dotted-key overrides, seeds.

``analysis_YAMLs/campaigns/pickplace.yaml``::

    simulator: pickplace            # which simulator flies it
    campaign: pickplace             # name written into every log's metadata
    mission_id: panda_pick_place_v1
    robot: {urdf: ../robots/panda.urdf, root: fixed, ee_frame: panda_hand_tcp,
            joints: [panda_joint1, ...], gripper: [panda_finger_joint1, panda_finger_joint2]}
    regime_keys: [shelf]            # parameters (last dotted part) that define the regime
    seeds: 2
    base: {task: {...}, controller: {...}, plant: {...}, log: {...}}
    variants: {incumbent: {}, low_onset: {controller.dls.onset: 0.005}, ...}

The URDF path is relative to the campaign file. Every parameter the simulator reads is in
:data:`PARAMETERS`; the base config gives exactly those keys, an override names one of them and
keeps its kind (errors name the file, the line and the nearest valid key).
"""
from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.errors import CheckinError
from analysis.robot import RobotConfig, RobotError
from analysis.yamlio import Field, YamlDoc, YamlError, check_fields, load_yaml, suggest

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
SIMULATOR = "pickplace"


class CampaignError(CheckinError):
    """A pick-and-place campaign file that is missing, malformed, or names unknown parameters."""


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _vector(n: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, list) and len(v) == n and all(map(_number, v))


#: kind -> (description, check)
_KINDS: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "number": ("a number", _number),
    "positive": ("a positive number", lambda v: _number(v) and v > 0),
    "nonnegative": ("a number >= 0", lambda v: _number(v) and v >= 0),
    "bool": ("true/false", lambda v: isinstance(v, bool)),
    "shelf": ("'far' or 'near'", lambda v: v in ("far", "near")),
    "vector3": ("a list of 3 numbers", _vector(3)),
    "vector7": ("a list of 7 numbers", _vector(7)),
}

#: Every parameter the simulator reads and its kind (see docs/robots.md for their meaning).
PARAMETERS: dict[str, str] = {
    "task.shelf": "shelf",
    "task.rate": "positive",
    "task.epoch_unix_s": "nonnegative",
    "task.initial_arm": "vector7",
    "task.pick": "vector3",
    "task.pick_yaw": "number",
    "task.place_far": "vector3",
    "task.place_near": "vector3",
    "task.place_yaw": "number",
    "task.approach_far": "vector3",
    "task.approach_near": "vector3",
    "task.approach_height": "nonnegative",
    "task.lift_height": "nonnegative",
    "task.object_width": "nonnegative",
    "task.target_rate": "positive",
    "task.segments.to_pregrasp": "positive",
    "task.segments.descend": "positive",
    "task.segments.close": "positive",
    "task.segments.lift": "positive",
    "task.segments.transport": "positive",
    "task.segments.lower": "positive",
    "task.segments.release": "positive",
    "task.segments.settle": "positive",
    "controller.gain_position": "positive",
    "controller.gain_orientation": "positive",
    "controller.max_linear_speed": "positive",
    "controller.max_angular_speed": "positive",
    "controller.dls.lambda_max": "nonnegative",
    "controller.dls.onset": "nonnegative",
    "controller.nullspace.joint_limit_gain": "nonnegative",
    "plant.velocity_lag_s": "positive",
    "plant.disturbance.std": "nonnegative",
    "plant.disturbance.tau": "positive",
    "plant.noise.position_std": "nonnegative",
    "plant.noise.velocity_std": "nonnegative",
    "plant.gripper.speed": "positive",
    "plant.gripper.appears_s": "nonnegative",
    "log.ee_pose_rate": "positive",
    "log.controller_rate": "positive",
    "log.phase_rate": "positive",
    "log.delay.joint_states_s": "nonnegative",
    "log.delay.ee_pose_s": "nonnegative",
    "log.delay.jitter_s": "nonnegative",
}


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists are values, not branches)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: a variant at one seed, with its fully resolved parameters."""

    campaign: str
    mission_id: str
    variant: str
    seed: int
    params: dict[str, Any]  # flat dotted keys -> values, overrides applied
    overrides: dict[str, Any]  # just this variant's
    regime_keys: tuple[str, ...]

    @property
    def regime(self) -> dict[str, str]:
        """Regime key -> value (as a string), e.g. ``{"shelf": "far"}``."""
        by_leaf = {k.rsplit(".", 1)[-1]: v for k, v in self.params.items()}
        return {key: str(by_leaf[key]) for key in self.regime_keys}

    def stem(self, several_seeds: bool) -> str:
        """File stem: ``<variant>``, or ``<variant>_s<seed>`` when a variant has several seeds."""
        return f"{self.variant}_s{self.seed}" if several_seeds else self.variant


@dataclass(frozen=True)
class Campaign:
    path: Path
    name: str
    mission_id: str
    seeds: int
    robot: RobotConfig
    gripper: tuple[str, ...]
    regime_keys: tuple[str, ...]
    base: dict[str, Any]  # flat
    variants: dict[str, dict[str, Any]]  # name -> flat overrides

    def runs(self, *, seeds: int | None = None, variants: list[str] | None = None, first_seed: int = 0) -> list[RunSpec]:
        """The campaign's runs, variant by variant, seed by seed (seed values ``first_seed`` ..
        ``first_seed + n - 1``).

        Raises:
            CampaignError: an unknown variant name (nearest suggested) or a bad seed count.
        """
        n = self.seeds if seeds is None else seeds
        if n < 1:
            raise CampaignError(f"{self.path}: seeds must be at least 1, got {n}")
        if first_seed < 0:
            raise CampaignError(f"{self.path}: --first-seed must be at least 0, got {first_seed}")
        chosen = list(self.variants) if not variants else list(variants)
        for v in chosen:
            if v not in self.variants:
                raise CampaignError(f"{self.path}: no variant '{v}'{suggest(v, self.variants)}; "
                                    f"variants: {', '.join(self.variants)}")
        return [RunSpec(self.name, self.mission_id, v, s, {**self.base, **self.variants[v]}, dict(self.variants[v]),
                        self.regime_keys) for v in chosen for s in range(first_seed, first_seed + n)]


_TOP: dict[str, Field] = {
    "simulator": Field(str, required=True, choices=(SIMULATOR,), help="which simulator flies the campaign"),
    "campaign": Field(str, required=True, help="campaign name"),
    "mission_id": Field(str, required=True, help="mission identifier written into each log"),
    "description": Field(str),
    "robot": Field(dict, required=True, help="urdf, root, ee_frame, joints, gripper"),
    "regime_keys": Field(list, default=[]),
    "seeds": Field(int, default=1, check=lambda n: None if n >= 1 else "must be at least 1"),
    "base": Field(dict, required=True, help="the base parameter tree"),
    "variants": Field(dict, required=True, help="variant name -> dotted-key overrides"),
}
_ROBOT: dict[str, Field] = {
    "urdf": Field(str, required=True, help="the URDF, relative to this file"),
    "root": Field(str, required=True, choices=("fixed",), help="the example's arm is fixed to the table"),
    "ee_frame": Field(str, required=True),
    "joints": Field(list, required=True, help="the arm joints the controller moves"),
    "gripper": Field(list, default=[], help="the gripper's finger joints (logged, locked in the arm model)"),
}


def _check_base(doc: YamlDoc, base: Mapping[str, Any]) -> None:
    for key in base:
        if key not in PARAMETERS:
            raise CampaignError(str(doc.error(("base", *key.split(".")),
                                              f"'{key}' is not a simulator parameter{suggest(key, PARAMETERS)}")))
    for key, kind in PARAMETERS.items():
        if key not in base:
            raise CampaignError(str(doc.error(("base",), f"missing parameter '{key}' ({_KINDS[kind][0]})")))
        what, ok = _KINDS[kind]
        if not ok(base[key]):
            raise CampaignError(str(doc.error(("base", *key.split(".")), f"'{key}' must be {what}, got {base[key]!r}")))


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read and check a pick-and-place campaign file (the robot model is loaded once, too).

    Raises:
        CampaignError: the file is missing or invalid YAML, a key is missing or unknown, a
            variant name is not an identifier, an override names no parameter (nearest
            suggested) or gives a value of the wrong kind, the robot cannot be loaded.
    """
    path = Path(path)
    try:
        doc = load_yaml(path)
        top = check_fields(doc, (), doc.data, _TOP, what="a pick-and-place campaign")
        robot = check_fields(doc, ("robot",), top["robot"], _ROBOT, what="the robot")
    except YamlError as err:
        raise CampaignError(str(err)) from None
    for key in ("joints", "gripper"):
        if not all(isinstance(j, str) for j in robot[key]):
            raise CampaignError(str(doc.error(("robot", key), "expected a list of joint names")))
    urdf = Path(robot["urdf"])
    config = RobotConfig(urdf=(urdf if urdf.is_absolute() else path.parent / urdf).resolve(), root="fixed",
                         ee_frame=robot["ee_frame"], joints=tuple(robot["joints"]))
    try:
        model = config.load()
    except RobotError as err:
        raise CampaignError(str(doc.error(("robot",), str(err)))) from None
    try:
        every = RobotConfig(urdf=config.urdf, root="fixed", ee_frame=config.ee_frame).load().joint_names
    except RobotError as err:  # pragma: no cover - the reduced model loaded, so the full one does
        raise CampaignError(str(doc.error(("robot",), str(err)))) from None
    for name in robot["gripper"]:
        if name not in every or name in robot["joints"]:
            raise CampaignError(str(doc.error(("robot", "gripper"), f"'{name}' is not a joint of {config.urdf.name} "
                                                                     f"outside the arm{suggest(name, every)}")))
    if len(model.joint_names) != 7:
        raise CampaignError(str(doc.error(("robot", "joints"), f"expected the 7 arm joints, got {len(model.joint_names)}")))
    base = flatten(top["base"])
    _check_base(doc, base)
    leaves = {k.rsplit(".", 1)[-1] for k in base}
    for key in top["regime_keys"]:
        if key not in leaves:
            raise CampaignError(str(doc.error(("regime_keys",), f"'{key}' names no parameter{suggest(str(key), leaves)}")))
    variants: dict[str, dict[str, Any]] = {}
    for name, overrides in top["variants"].items():
        where = ("variants", name)
        if not isinstance(name, str) or not _NAME.match(name):
            raise CampaignError(str(doc.error(where, f"variant name {name!r} must be an identifier (letters, digits, _)")))
        overrides = overrides or {}
        if not isinstance(overrides, dict):
            raise CampaignError(str(doc.error(where, "expected a mapping of dotted keys to values")))
        flat = flatten(overrides)
        for key, value in flat.items():
            if key not in PARAMETERS:
                raise CampaignError(str(doc.error(where, f"variant '{name}' overrides '{key}', which is not a "
                                                         f"parameter{suggest(key, PARAMETERS)}")))
            what, ok = _KINDS[PARAMETERS[key]]
            if not ok(value):
                raise CampaignError(str(doc.error(where, f"variant '{name}': '{key}' must be {what}, got {value!r}")))
        variants[name] = flat
    if not variants:
        raise CampaignError(f"{path}: 'variants' is empty")
    return Campaign(path=path, name=top["campaign"], mission_id=top["mission_id"], seeds=int(top["seeds"]),
                    robot=config, gripper=tuple(robot["gripper"]), regime_keys=tuple(top["regime_keys"]),
                    base=base, variants=variants)
