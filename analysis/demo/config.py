"""Campaign files: a base config, variants as dotted-key overrides, seeds, run defaults.

A campaign YAML (``analysis_YAMLs/campaigns/demo.yaml``)::

    campaign: demo                  # name written into every log's metadata
    mission_id: inspection_pass_v1
    seeds: 1                        # seeds per variant (seed values 0..N-1)
    base:                           # the full parameter tree (nested mappings)
      mission: {targeting: on, duration: 60.0, rate: 50.0, ...}
      controller: {...}
      plant: {...}
    variants:                       # name -> {dotted.key: value}
      incumbent: {}
      low_onset: {controller.base.gamma_regularization.floor: 0.020}

Parameters are handled flat, as ``{"controller.base.gamma_regularization.floor": 0.05, ...}``
(:func:`flatten`); an override must name a key of the base config (the error names the
campaign file, the line, the variant and the nearest valid key) and keep its type.
"""
from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from analysis.errors import CheckinError
from analysis.yamlio import Field, YamlDoc, YamlError, check_fields, load_yaml, suggest

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class CampaignError(CheckinError):
    """A campaign file that is missing, malformed, or names parameters that do not exist."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: a variant at one seed, with its fully resolved parameters."""

    campaign: str
    mission_id: str
    variant: str
    seed: int
    params: dict[str, Any]          # flat dotted keys -> values, overrides applied
    overrides: dict[str, Any]       # just this variant's overrides

    @property
    def targeting(self) -> bool:
        return bool(self.params["mission.targeting"])

    @property
    def run_id(self) -> str:
        return f"{self.campaign}/{self.variant}/s{self.seed}"

    def stem(self, several_seeds: bool) -> str:
        """File stem: ``<variant>``, or ``<variant>_s<seed>`` when a variant has several seeds."""
        return f"{self.variant}_s{self.seed}" if several_seeds else self.variant


@dataclass(frozen=True)
class Campaign:
    path: Path
    name: str
    mission_id: str
    seeds: int
    base: dict[str, Any]                       # flat
    variants: dict[str, dict[str, Any]]        # name -> flat overrides

    @property
    def duration(self) -> float:
        """The base mission length, s (``mission.duration``)."""
        return float(self.base["mission.duration"])

    @property
    def rate(self) -> float:
        """The base control and log rate, Hz (``mission.rate``)."""
        return float(self.base["mission.rate"])

    def params(self, variant: str) -> dict[str, Any]:
        return {**self.base, **self.variants[variant]}

    def runs(self, *, seeds: int | None = None, variants: list[str] | None = None,
             duration: float | None = None, rate: float | None = None, first_seed: int = 0) -> list[RunSpec]:
        """The campaign's runs, variant by variant, seed by seed (seed values ``first_seed`` ..
        ``first_seed + n - 1``: another set of seeds flies the same campaign under other noise).

        Raises:
            CampaignError: an unknown variant name (nearest suggested) or a bad count.
        """
        n = self.seeds if seeds is None else seeds
        if n < 1:
            raise CampaignError(f"{self.path}: --seeds must be at least 1, got {n}")
        if first_seed < 0:
            raise CampaignError(f"{self.path}: --first-seed must be at least 0, got {first_seed}")
        chosen = list(self.variants) if not variants else list(variants)
        for v in chosen:
            if v not in self.variants:
                raise CampaignError(f"{self.path}: no variant '{v}'{suggest(v, self.variants)}; "
                                    f"variants: {', '.join(self.variants)}")
        cli = {}
        if duration is not None:
            if not duration > 0:
                raise CampaignError(f"{self.path}: --duration must be positive, got {duration}")
            cli["mission.duration"] = float(duration)
        if rate is not None:
            if not rate > 0:
                raise CampaignError(f"{self.path}: --rate must be positive, got {rate}")
            cli["mission.rate"] = float(rate)
        return [RunSpec(self.name, self.mission_id, v, s, {**self.params(v), **cli}, dict(self.variants[v]))
                for v in chosen for s in range(first_seed, first_seed + n)]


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


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`flatten`."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *head, last = key.split(".")
        for part in head:
            node = node.setdefault(part, {})
        node[last] = value
    return out


def to_yaml(flat: Mapping[str, Any]) -> str:
    """The resolved parameters as a nested YAML document (the ``config.yaml`` attachment)."""
    return yaml.safe_dump(unflatten(flat), sort_keys=False, default_flow_style=None)


#: Every parameter the simulator reads, and the kind of value it must hold. The base config
#: of a campaign must give exactly these keys (an unknown one is most likely a typo).
PARAMETERS: dict[str, str] = {
    "mission.targeting": "bool", "mission.duration": "number", "mission.rate": "number",
    "mission.phases.approach": "number", "mission.phases.retreat": "number",
    "mission.pass_start": "vector3", "mission.inspect_start": "vector3", "mission.inspect_end": "vector3",
    "mission.pass_end": "vector3", "mission.hold_station": "bool", "mission.ee_offset": "vector3",
    "mission.target": "vector3", "mission.camera_half_fov_deg": "number", "mission.initial_arm": "vector7",
    "controller.com.gain": "number", "controller.com.weight": "number",
    "controller.base.attitude.gain": "number", "controller.base.attitude.weight": "number",
    "controller.base.gamma_regularization.floor": "number", "controller.base.gamma_regularization.damping": "number",
    "controller.ee.position.gain": "number", "controller.ee.position.weight": "number",
    "controller.ee.pointing.gain": "number", "controller.ee.pointing.weight": "number",
    "controller.j_oplus.soft_floor": "number", "controller.j_oplus.hard_floor": "number",
    "controller.j_oplus.damping": "number",
    "plant.rate_limits.base_linear": "number", "plant.rate_limits.base_angular": "number",
    "plant.rate_limits.joint": "number", "plant.disturbance.linear_std": "number",
    "plant.disturbance.angular_std": "number", "plant.disturbance.tau": "number",
    "plant.noise.position_std": "number", "plant.noise.attitude_std": "number", "plant.noise.joint_std": "number",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_KINDS: dict[str, tuple[str, Any]] = {
    "number": ("a number", _is_number),
    "bool": ("true/false", lambda v: isinstance(v, bool)),
    "vector3": ("a list of 3 numbers", lambda v: isinstance(v, list) and len(v) == 3 and all(map(_is_number, v))),
    "vector7": ("a list of 7 numbers", lambda v: isinstance(v, list) and len(v) == 7 and all(map(_is_number, v))),
}


_SWITCH = {"on": True, "off": False, "true": True, "false": False}


def normalize(flat: dict[str, Any]) -> dict[str, Any]:
    """Switch parameters written as the strings ``"on"``/``"off"`` become booleans."""
    return {k: (_SWITCH[v.lower()] if PARAMETERS.get(k) == "bool" and isinstance(v, str) and v.lower() in _SWITCH
                else v) for k, v in flat.items()}


def check_base(doc: YamlDoc, base: Mapping[str, Any]) -> None:
    """The base config names every simulator parameter, nothing else, each of the right kind.

    Raises:
        CampaignError: a missing or unknown key (nearest suggested) or a value of the wrong kind,
            naming the file, the line and the dotted key.
    """
    for key in base:
        if key not in PARAMETERS:
            where = ("base", *key.split("."))
            raise CampaignError(str(doc.error(where, f"'{key}' is not a simulator parameter{suggest(key, PARAMETERS)}")))
    for key, kind in PARAMETERS.items():
        if key not in base:
            raise CampaignError(str(doc.error(("base",), f"missing parameter '{key}' ({_KINDS[kind][0]})")))
        what, ok = _KINDS[kind]
        if not ok(base[key]):
            raise CampaignError(str(doc.error(("base", *key.split(".")), f"'{key}' must be {what}, got {base[key]!r}")))


_TOP: dict[str, Field] = {
    "campaign": Field(str, required=True, help="campaign name"),
    "mission_id": Field(str, required=True, help="mission identifier written into each log"),
    "description": Field(str),
    "seeds": Field(int, default=1, check=lambda n: None if n >= 1 else "must be at least 1"),
    "base": Field(dict, required=True, help="the base parameter tree"),
    "variants": Field(dict, required=True, help="variant name -> dotted-key overrides"),
}


def _same_kind(base: Any, new: Any) -> bool:
    if isinstance(base, bool) or isinstance(new, bool):
        return isinstance(base, bool) and isinstance(new, bool)
    if isinstance(base, (int, float)):
        return isinstance(new, (int, float))
    if isinstance(base, list):
        return isinstance(new, list) and len(new) == len(base)
    return isinstance(new, type(base))


def load_campaign(path: str | os.PathLike) -> Campaign:
    """Read and check a campaign file.

    Raises:
        CampaignError: the file is missing or invalid YAML, a required key is missing, a
            variant name is not an identifier, an override names no key of the base config
            (nearest valid key suggested) or changes a value's type.
    """
    path = Path(path)
    try:
        doc: YamlDoc = load_yaml(path)
        top = check_fields(doc, (), doc.data, _TOP, what="a campaign")
    except YamlError as err:
        raise CampaignError(str(err)) from None
    base = normalize(flatten(top["base"]))
    check_base(doc, base)
    variants: dict[str, dict[str, Any]] = {}
    for name, overrides in top["variants"].items():
        where = ("variants", name)
        if not isinstance(name, str) or not _NAME.match(name):
            raise CampaignError(str(doc.error(where, f"variant name {name!r} must be an identifier (letters, digits, _)")))
        overrides = overrides or {}
        if not isinstance(overrides, dict):
            raise CampaignError(str(doc.error(where, "expected a mapping of dotted keys to values")))
        flat = normalize(flatten(overrides))
        for key, value in flat.items():
            if key not in base:
                raise CampaignError(str(doc.error(where, f"variant '{name}' overrides '{key}', which is not a key of "
                                                         f"the base config{suggest(key, base)}")))
            if not _same_kind(base[key], value):
                raise CampaignError(str(doc.error(where, f"variant '{name}': '{key}' is {base[key]!r} in the base "
                                                         f"config; {value!r} is not the same kind of value")))
        variants[name] = flat
    if not variants:
        raise CampaignError(f"{path}: 'variants' is empty")
    return Campaign(path=path, name=top["campaign"], mission_id=top["mission_id"], seeds=int(top["seeds"]),
                    base=base, variants=variants)
