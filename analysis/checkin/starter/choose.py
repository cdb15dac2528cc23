"""The starter's choices: which candidates are active, the clock, the phase window, the runs
section (where the logs are, relative to the project; who each run is) and the experiment's name."""
from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from analysis.checkin.starter.candidates import Candidate
from analysis.checkin.starter.facts import TopicFacts
from analysis.checkin.starter.survey import Survey
from analysis.checkin.starter.text import ident
from analysis.schema.template import RECORD_COLUMNS

#: how many signals a starter reduces into metrics (the rest are written commented out)
ACTIVE = 6
#: metadata keys that never define a regime
_NOT_REGIME = {"run_id", "variant", "seed", "params", "tool_version", "git_commit", "mission_id", "campaign",
               "regime_keys", "joints", "gripper", "robot", "experiment", "serialized_metadata"}
#: metadata keys that name the experiment, in order of preference
_EXPERIMENT_KEYS = ("experiment", "campaign", "mission", "mission_id", "project")
#: folder names that say where logs are kept, not what the experiment is
_GENERIC = {"logs", "log", "runs", "run", "data", "recordings", "recording", "bags", "bag", "rosbags", "rosbag",
            "rosbag2", "mcap", "mcaps", "records", "raw", "input", "inputs", "tmp", "temp", "output", "outputs", "nightly"}
_DATED = re.compile(r"(logs?_)?(\d{4}[-_]?\d{2}[-_]?\d{2}.*|[A-Z][a-z]{2}\d{2}_\d{2}|rosbag2_\d{4}_.*)")
#: the order a topic's candidates are taken in (vectors and orientations say most)
_ROLE_ORDER = {"vector": 0, "orientation": 1, "joint": 2, "measure": 3}


@dataclass
class Choice:
    """What the starter makes active."""

    active: list[Candidate] = field(default_factory=list)
    constants_only: bool = False  # nothing varies: the active ones are constants (still worth tracking night to night)
    phase: Candidate | None = None
    counted: Candidate | None = None  # no metric candidate: the text (or state) whose samples are counted
    clock: TopicFacts | None = None

    @property
    def chosen(self) -> list[Candidate]:
        """Every active topic signal (metrics', the phase's, the counted one's)."""
        out = list(self.active)
        for c in (self.phase, self.counted):
            if c is not None and c not in out:
                out.append(c)
        return out


def _clock_key(f: TopicFacts) -> tuple[bool, bool, bool, int]:
    """A clock is steady, spans most of its log and has many messages."""
    return (f.timing.steady and f.span_fraction >= 0.8, f.span_fraction >= 0.5, f.timing.steady, f.count)


def choose(found: Survey) -> Choice:
    """Active candidates (one per topic in turn, the most relevant topic first, up to :data:`ACTIVE`),
    the phase window, and the clock."""
    choice = Choice()
    decoded = found.decoded()
    usable = [f for f in decoded if not f.infrastructure and f.span_fraction >= 0.5 and f.timing.steady] or \
        [f for f in decoded if not f.infrastructure and f.span_fraction >= 0.5] or \
        [f for f in decoded if not f.infrastructure] or decoded
    queues = {f.topic: sorted((c for c in found.candidates[f.topic].candidates if c.metric),
                              key=lambda c: _ROLE_ORDER[c.role]) for f in usable}
    if not any(queues.values()):  # nothing varies: track the numbers that are there
        queues = {f.topic: [c for c in found.candidates[f.topic].candidates if c.role == "constant" and c.ndim == 1]
                  for f in usable}
        choice.constants_only = any(queues.values())
    while len(choice.active) < ACTIVE and any(queues.values()):
        for q in queues.values():
            if q and len(choice.active) < ACTIVE:
                choice.active.append(q.pop(0))
    phases = [c for f in decoded if not f.infrastructure for c in found.candidates[f.topic].candidates if c.role == "phase"]
    choice.phase = phases[0] if phases else None
    if not choice.active and choice.phase is None:
        everything = [c for f in decoded for c in found.candidates[f.topic].candidates]
        counted = [c for c in everything if c.role in ("text", "phase")] or [c for c in everything if c.ndim == 1] \
            or everything
        choice.counted = counted[0] if counted else None
    topics = [c.topic for c in choice.active] or [c.topic for c in choice.chosen] or [f.topic for f in decoded]
    pool = [found.topics[t] for t in dict.fromkeys(topics)]
    choice.clock = max(pool, key=_clock_key) if pool else None  # a tie: the first, the most relevant
    return choice


# --- runs ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Runs:
    """The runs section: where the logs are (relative to the project root) and who each run is."""

    path: str
    glob: str
    record: str | None
    keys: dict[str, list[str]]
    incumbent: str
    regimes: list[str]


def _folder_and_glob(paths: Sequence[Path]) -> tuple[Path, str]:
    folders = {Path(os.path.abspath(p.parent)) for p in paths}
    if len(folders) == 1:
        (folder,) = folders
        return folder, paths[0].name if len(paths) == 1 else "*.mcap"
    common = Path(os.path.commonpath([str(f) for f in folders]))
    depths = {len(Path(os.path.abspath(p)).relative_to(common).parts) for p in paths}
    glob = "*/" * (depths.pop() - 1) + "*.mcap" if len(depths) == 1 else "**/*.mcap"
    return common, glob


def runs_of(paths: Sequence[Path], found: Survey, root: Path) -> Runs:
    """The runs section for ``paths`` (the logs read) in the project at ``root``: ``path`` relative
    to the root when the logs are inside it (``run`` resolves it there from anywhere in the
    project), else absolute; the metadata record that names a variant (none: variants from the
    file names)."""
    folder, glob = _folder_and_glob(paths)
    try:
        where = str(folder.relative_to(root.absolute())) or "."
    except ValueError:
        where = str(folder)
    record = next((n for n, keys in found.metadata.items() if "variant" in keys), None)
    keys = found.metadata.get(record, {}) if record else {}
    incumbent = keys["variant"][0] if keys.get("variant") else paths[0].stem
    regimes = [k for k, v in keys.items() if k not in _NOT_REGIME and k not in RECORD_COLUMNS and 1 < len(v) <= 4]
    return Runs(where, glob, record, keys, incumbent, regimes)


# --- the experiment's name ------------------------------------------------------------

def experiment_name(paths: Sequence[Path], found: Survey, root: Path) -> tuple[str, str]:
    """The experiment's name and where it came from: a metadata key naming it (one value in
    every log), else the nearest folder above the logs whose name is not a generic one (``logs``,
    ``runs``, a date, a rosbag2 bag's own folder), never above the project root; else
    ``experiment``."""
    for record in found.metadata.values():
        for key in _EXPERIMENT_KEYS:
            values = record.get(key, [])
            if len(values) == 1 and ident(values[0]) != "signal":
                return ident(values[0]), f"the metadata's {key}"
    stems = {p.stem for p in paths} | {re.sub(r"_\d+$", "", p.stem) for p in paths}
    folder, _ = _folder_and_glob(paths)
    top = root.absolute()
    for candidate in (folder, *folder.parents):
        name = candidate.name
        generic = not name or name.lower() in _GENERIC or _DATED.fullmatch(name) or name in stems
        if not generic:
            return ident(name), f"the folder {name}"
        if candidate == top:
            break
    return "experiment", "no folder or metadata names it"
