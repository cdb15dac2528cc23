"""A check-in's night in the history: what moved since earlier nights, and what changed.

:mod:`analysis.history` writes ``history.json`` into a check-in folder after appending it to
the history store (:func:`analysis.contract.layout.history_db`); the report (page 1) and the
wiki placer read it back through :func:`load_history`. Like every record of the contract, each
class has ``to_dict`` and a checked ``from_dict`` (a missing key or a wrong type is one
:class:`~analysis.contract.records.ContractError` naming the file and the key path).

- :class:`Change`: one thing that differs between two nights (a run parameter, the template,
  the commit of the code that flew the runs or of the tool that checked them in, the regime).
- :class:`Step`: a level shift of one variant's metric across nights found by the history's
  rule (``rule`` in the note says it), with the levels before and after and what changed.
- :class:`MetricDelta`: one headline metric of one variant against the previous night.
- :class:`HistoryNote`: the night: its steps, the steps of the nights just before, "since last
  night", the rule, and where it all came from.
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from analysis.contract.layout import CheckinPaths
from analysis.contract.records import READ_VERSIONS, SCHEMA_VERSION, ContractError, FileRef, Json, _Doc

#: What a step means for the metric: worse or better in the direction the claims give the
#: metric (lower or higher is better), or a change of a metric whose better direction no claim says.
StepKind = Literal["regression", "improvement", "change"]
STEP_KINDS: tuple[StepKind, ...] = ("regression", "improvement", "change")
#: What a :class:`Change` is about.
ChangeKind = Literal["parameter", "code commit", "tool commit", "template", "regime"]
CHANGE_KINDS: tuple[ChangeKind, ...] = ("parameter", "code commit", "tool commit", "template", "regime")


def _plain(value: Json) -> str:
    """A parameter's value as the run metadata gave it (JSON text; absent for a missing key)."""
    return "(absent)" if value is None else json.dumps(value, sort_keys=True) if not isinstance(value, str) else value


@dataclass(frozen=True)
class Change:
    """One difference between a night and the night before it (``key``: the parameter's
    dotted name; empty for the other kinds)."""

    kind: ChangeKind
    key: str
    before: Json
    after: Json

    def text(self) -> str:
        """``controller.gain 0.5 -> 0.4``, ``template sha256 1a2b3c4d5e6f -> ...``."""
        if self.kind == "parameter":
            return f"{self.key} {_plain(self.before)} -> {_plain(self.after)}"
        if self.kind in ("template", "tool commit", "code commit"):
            short = [str(x)[:12] if x is not None else "(none)" for x in (self.before, self.after)]
            what = "template sha256" if self.kind == "template" else self.kind
            return f"{what} {short[0]} -> {short[1]}"
        return f"{self.kind} {_plain(self.before)} -> {_plain(self.after)}"

    def to_dict(self) -> dict[str, Json]:
        return {"kind": self.kind, "key": self.key, "before": self.before, "after": self.after}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Change:
        d = _Doc(data, where)
        for key in ("before", "after"):
            if key not in d.data:
                raise ContractError(f"{where}: missing key '{key}'")
        return cls(kind=d.choice("kind", CHANGE_KINDS), key=d.text("key"), before=d.data["before"], after=d.data["after"])


def _changes(d: _Doc, key: str) -> tuple[Change, ...]:
    return tuple(Change.from_dict(x.data, x.where) for x in d.each(key))


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


@dataclass(frozen=True)
class Step:
    """A shift of one variant's metric between two runs of nights.

    ``night`` is the first night at the new level and ``previous_night`` the last night at the
    old one; ``before`` and ``after`` are the mean night levels of the two runs of nights
    (``nights_before``, ``nights_after`` of them); ``noise`` is the standard deviation of one
    night's level the rule used and ``z`` the shift in units of its own standard error.
    ``changes``: what differs between ``previous_night`` and ``night`` for this variant.
    """

    variant: str
    metric: str
    unit: str
    night: str
    checkin_id: str
    previous_night: str
    before: float
    after: float
    nights_before: int
    nights_after: int
    noise: float
    z: float
    kind: StepKind
    better: str | None
    changes: tuple[Change, ...] = ()

    @property
    def relative(self) -> float | None:
        """(after - before) / |before|; None when the level before is 0."""
        return (self.after - self.before) / abs(self.before) if self.before else None

    def to_dict(self) -> dict[str, Json]:
        return {"variant": self.variant, "metric": self.metric, "unit": self.unit, "night": self.night,
                "checkin_id": self.checkin_id, "previous_night": self.previous_night, "before": self.before,
                "after": self.after, "nights_before": self.nights_before, "nights_after": self.nights_after,
                "noise": self.noise, "z": _finite(self.z), "kind": self.kind, "better": self.better,
                "changes": [c.to_dict() for c in self.changes]}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Step:
        d = _Doc(data, where)
        better = d.opt_text("better")
        z = d.opt_number("z")
        return cls(variant=d.text("variant"), metric=d.text("metric"), unit=d.text("unit"), night=d.text("night"),
                   checkin_id=d.text("checkin_id"), previous_night=d.text("previous_night"),
                   before=d.number("before"), after=d.number("after"), nights_before=d.integer("nights_before"),
                   nights_after=d.integer("nights_after"), noise=d.number("noise"),
                   z=math.inf if z is None else z, kind=d.choice("kind", STEP_KINDS),
                   better=better, changes=_changes(d, "changes"))


@dataclass(frozen=True)
class MetricDelta:
    """A headline metric of one variant tonight and on the previous night (None: no usable value)."""

    metric: str
    unit: str
    variant: str
    value: float | None
    previous: float | None

    @property
    def relative(self) -> float | None:
        if self.value is None or self.previous is None or self.previous == 0:
            return None
        return (self.value - self.previous) / abs(self.previous)

    def to_dict(self) -> dict[str, Json]:
        return {"metric": self.metric, "unit": self.unit, "variant": self.variant, "value": _finite(self.value),
                "previous": _finite(self.previous)}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> MetricDelta:
        d = _Doc(data, where)
        return cls(metric=d.text("metric"), unit=d.text("unit"), variant=d.text("variant"),
                   value=d.opt_number("value"), previous=d.opt_number("previous"))


@dataclass(frozen=True)
class HistoryNote:
    """One check-in's night in the history of its experiment (``history.json``).

    ``nights``: how many nights the experiment's series holds up to this one; ``steps``: the
    steps found on this night; ``recent_steps``: those of the nights just before it (newest
    first); ``since_last_night``: each headline metric of each variant against the previous
    night's check-in (``previous_checkin_id``), with ``changes`` (the whole check-in: template,
    tool commit) and ``variant_changes`` (per variant: parameters, code commit, regime).
    ``inputs``: the check-ins the series came from (manifest path and sha256).
    """

    experiment: str
    checkin_id: str
    night: str
    nights: int
    previous_checkin_id: str | None
    previous_night: str | None
    steps: tuple[Step, ...]
    recent_steps: tuple[Step, ...]
    since_last_night: tuple[MetricDelta, ...]
    changes: tuple[Change, ...]
    variant_changes: Mapping[str, tuple[Change, ...]]
    rule: str
    database: str
    inputs: tuple[FileRef, ...]
    tool_version: str
    git_commit: str
    time: str
    schema_version: int = field(default=SCHEMA_VERSION)

    def to_dict(self) -> dict[str, Json]:
        return {"schema_version": self.schema_version, "experiment": self.experiment, "checkin_id": self.checkin_id,
                "night": self.night, "nights": self.nights, "previous_checkin_id": self.previous_checkin_id,
                "previous_night": self.previous_night, "steps": [s.to_dict() for s in self.steps],
                "recent_steps": [s.to_dict() for s in self.recent_steps],
                "since_last_night": [m.to_dict() for m in self.since_last_night],
                "changes": [c.to_dict() for c in self.changes],
                "variant_changes": {v: [c.to_dict() for c in cs] for v, cs in self.variant_changes.items()},
                "rule": self.rule, "database": self.database, "inputs": [f.to_dict() for f in self.inputs],
                "tool_version": self.tool_version, "git_commit": self.git_commit, "time": self.time}

    @classmethod
    def from_dict(cls, data: Any, where: str = "history") -> HistoryNote:
        d = _Doc(data, where)
        version = d.integer("schema_version")
        if version < 3 or version not in READ_VERSIONS:  # history.json came with version 3
            raise ContractError(f"{where}: history schema version {version}; this tool reads versions 3 to {SCHEMA_VERSION}: "
                                "run `checkin nightly` again (or delete the file)")
        vc = d.mapping("variant_changes")
        variant_changes = {}
        for variant, items in vc.items():
            if not isinstance(items, list):
                raise ContractError(f"{where}.variant_changes.{variant}: expected a list")
            variant_changes[variant] = tuple(Change.from_dict(x, f"{where}.variant_changes.{variant}[{i}]")
                                             for i, x in enumerate(items))
        return cls(experiment=d.text("experiment"), checkin_id=d.text("checkin_id"), night=d.text("night"),
                   nights=d.integer("nights"), previous_checkin_id=d.opt_text("previous_checkin_id"),
                   previous_night=d.opt_text("previous_night"),
                   steps=tuple(Step.from_dict(x.data, x.where) for x in d.each("steps")),
                   recent_steps=tuple(Step.from_dict(x.data, x.where) for x in d.each("recent_steps")),
                   since_last_night=tuple(MetricDelta.from_dict(x.data, x.where) for x in d.each("since_last_night")),
                   changes=_changes(d, "changes"), variant_changes=variant_changes, rule=d.text("rule"),
                   database=d.text("database"),
                   inputs=tuple(FileRef.from_dict(x.data, x.where) for x in d.each("inputs")),
                   tool_version=d.text("tool_version"), git_commit=d.text("git_commit"), time=d.text("time"),
                   schema_version=version)


def history_document(note: HistoryNote) -> bytes:
    """What ``history.json`` holds."""
    return (json.dumps(note.to_dict(), indent=1, sort_keys=True) + "\n").encode()


def load_history(folder: Path) -> HistoryNote | None:
    """The ``history.json`` of a check-in folder; None when the night was not appended to a history.

    Raises:
        ContractError: the file exists but cannot be read, is not JSON or does not follow the record.
    """
    path = CheckinPaths(Path(folder)).history_json
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as err:
        raise ContractError(f"{path}: cannot read: {err.strerror or err}") from err
    try:
        doc = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ContractError(f"{path}: not valid JSON ({err})") from None
    return HistoryNote.from_dict(doc, str(path))
