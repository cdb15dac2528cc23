"""A decoded topic's fields as signal candidates for the starter template.

Each candidate has a role, which decides whether it can be active and what a metric reduces:

- ``measure``: a number that varies (a float, or an integer of many values): reduced as is;
- ``vector``: a struct or short fixed array of floats (``pose.position``: x, y, z): reduced
  through its norm;
- ``orientation``: a quaternion (x, y, z, w): reduced as the angle it turned from its first sample
  (``angle_from_first``), in rad; the norm of a quaternion is 1 and says nothing;
- ``joint``: an element of a sequence picked by name (``JointState.position`` of ``elbow``), for
  every sequence a name array of the same message lists, whether or not the names ever change
  (ROS promises no order): a measure;
- ``phase``: text with a few distinct values that persist (a task phase): a window candidate,
  held until it changes;
- ``state``: bools and integers with few values (modes, flags, enums): held, never a metric;
- ``constant``, ``text``: a field that never changes, free text (log lines): listed, not active.

Each candidate is aligned by the check-in's own rule (:func:`analysis.checkin.alignment.alignment_rule`,
asked with the topic's log times and the values the run will see): the starter writes no
tolerance, and ``hold: true`` only where the rule would sample what the starter judges a state
(an ``int32`` mode, a flag picked by name) or a topic published twice (one log time is a
constant already).

Never candidates: time-like fields (stamps, ``timestamp``, fields whose values run with the log
clock: epoch seconds or nanoseconds, elapsed time), frame ids, covariances, and sequences that no
name array indexes. They may still be a signal's ``time:`` (a stamp), which the topic's comment
says.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from analysis.checkin.alignment import alignment_rule, is_state, period_ns
from analysis.checkin.fields import FieldError, field_values
from analysis.checkin.starter.facts import TopicFacts
from analysis.checkin.starter.text import ident, shown
from analysis.ingest.info import string_rows

Columns = dict[str, np.ndarray]

#: a text field with 2..PHASE_VALUES distinct values that persist is a phase (a window candidate)
PHASE_VALUES = 12
#: ... persisting: at least this many messages per value change on average
PHASE_RUN = 5
#: an integer field with at most this many distinct values is a state (mode, flag, enum)
STATE_VALUES = 12
#: a fixed array of at most this many floats is a vector (a longer one is listed, not reduced)
VECTOR_MAX = 6
#: at most this many candidates of one topic are written (a JointState of 40 joints: the rest are counted)
PER_TOPIC = 24
#: leaf names of time fields
_TIME_NAMES = {"stamp", "timestamp", "time", "t", "ts", "epoch", "unix_time", "utc_time", "time_ns", "time_us", "time_ms",
               "time_s", "timestamp_ns", "timestamp_us", "timestamp_ms", "timestamp_s", "stamp_ns"}
#: (seconds, fraction) leaves of the stamp structs of ROS 2, ROS 1 and protobuf
_STAMP_PAIRS = ({"sec", "nanosec"}, {"secs", "nsecs"}, {"seconds", "nanos"}, {"sec", "nsec"})
#: per-unit clock rates a time-like value runs at: s, ms, us, ns per second
_CLOCK_RATES = (1.0, 1e3, 1e6, 1e9)

#: (message type, field prefix) -> unit, for the standard ROS 2 types; first match wins
_UNITS: tuple[tuple[str, str, str], ...] = (
    ("sensor_msgs/msg/JointState", "position", "rad"),
    ("sensor_msgs/msg/JointState", "velocity", "rad/s"),
    ("sensor_msgs/msg/JointState", "effort", "N m"),
    ("sensor_msgs/msg/Imu", "angular_velocity", "rad/s"),
    ("sensor_msgs/msg/Imu", "linear_acceleration", "m/s^2"),
    ("sensor_msgs/msg/Temperature", "temperature", "degC"),
    ("sensor_msgs/msg/MagneticField", "magnetic_field", "T"),
    ("sensor_msgs/msg/FluidPressure", "fluid_pressure", "Pa"),
    ("sensor_msgs/msg/BatteryState", "voltage", "V"),
    ("sensor_msgs/msg/BatteryState", "current", "A"),
    ("sensor_msgs/msg/NavSatFix", "latitude", "deg"),
    ("sensor_msgs/msg/NavSatFix", "longitude", "deg"),
    ("sensor_msgs/msg/NavSatFix", "altitude", "m"),
    ("", "position", "m"),
    ("", "translation", "m"),
    ("", "twist.linear", "m/s"),
    ("", "twist.angular", "rad/s"),
    ("geometry_msgs/msg/Twist", "linear", "m/s"),
    ("geometry_msgs/msg/Twist", "angular", "rad/s"),
    ("", "wrench.force", "N"),
    ("", "wrench.torque", "N m"),
    ("geometry_msgs/msg/Wrench", "force", "N"),
    ("geometry_msgs/msg/Wrench", "torque", "N m"),
)


@dataclass
class Candidate:
    """One signal the starter can declare (``spec``: its keys besides its name)."""

    name: str
    topic: str
    role: str
    spec: dict[str, object]
    comment: str
    values: list[str] = field(default_factory=list)  # a phase's values, the most frequent first
    ndim: int = 1  # 2: a vector (N, k) as logged

    @property
    def reduced(self) -> str:
        """The 1-D signal a metric of this candidate reduces."""
        derived = self.derived
        return derived[0][0] if derived else self.name

    @property
    def derived(self) -> list[tuple[str, dict[str, object]]]:
        """The derived signals written with it: a vector's norm, an orientation's angle, the
        first element of a longer array."""
        if self.role == "vector":
            return [(f"{self.name}_norm", {"norm": self.name})]
        if self.role == "orientation":
            return [(f"{self.name}_angle", {"angle_from_first": self.name})]
        if self.ndim == 2:
            return [(f"{self.name}_0", {"column": [self.name, 0]})]
        return []

    @property
    def metric(self) -> bool:
        """Whether it can be reduced into a headline metric."""
        return self.role in ("measure", "vector", "orientation", "joint")


@dataclass
class TopicCandidates:
    """A topic's candidates, its stamp structs (each usable as a signal's ``time:``), its other
    time-like fields, and how many candidates were left out past :data:`PER_TOPIC`."""

    candidates: list[Candidate]
    stamps: list[str]
    time_fields: list[str]
    more: int = 0
    names: dict[str, list[str]] = field(default_factory=dict)  # name arrays -> the names they hold


def unit_of(schema: str, key: str) -> str:
    """The unit a standard message type gives ``key`` (``""`` when none)."""
    dotted = f".{key}."
    for kind, prefix, unit in _UNITS:
        if (not kind or kind == schema) and (key == prefix or key.startswith(prefix + ".") or f".{prefix}." in dotted
                                             or key.endswith("." + prefix)):
            return unit
    return ""


def _leaf(key: str) -> str:
    return key.rsplit(".", 1)[-1]


def _parent(key: str) -> str:
    return key.rsplit(".", 1)[0] if "." in key else ""


def _float(col: np.ndarray) -> bool:
    return np.issubdtype(col.dtype, np.floating)


def _number(col: np.ndarray) -> bool:
    return col.dtype != bool and np.issubdtype(col.dtype, np.number)


def _time_named(key: str) -> bool:
    leaf = _leaf(key).lower()
    return leaf in _TIME_NAMES or leaf.endswith(("_stamp", "_timestamp")) or leaf.startswith("timestamp")


def runs_with_clock(values: np.ndarray, t_ns: np.ndarray) -> bool:
    """Whether ``values`` are a clock: non-decreasing and advancing at 1 s per second in s, ms,
    us or ns (epoch times, elapsed time), or epoch-like in magnitude and non-decreasing."""
    v = values.astype(np.float64, copy=False)
    ok = np.isfinite(v)
    if ok.sum() < 2:
        return bool(ok.any() and _epoch_like(float(v[ok][0])))
    v, t = v[ok], t_ns[ok]
    d = np.diff(v)
    if np.count_nonzero(d < 0) > 0.05 * d.size:
        return False
    dt = (int(t[-1]) - int(t[0])) * 1e-9
    if dt > 0:
        rate = (v[-1] - v[0]) / dt
        if any(abs(rate / r - 1.0) < 0.05 for r in _CLOCK_RATES):
            return True
    return _epoch_like(float(np.median(v)))


def _epoch_like(x: float) -> bool:
    """A magnitude of an epoch time after 1973 in s, ms, us or ns (before 2096)."""
    return any(1e8 <= x / r <= 4e9 for r in _CLOCK_RATES)


def _stamp_prefixes(keys: list[str]) -> set[str]:
    """Struct prefixes that are time stamps (``header.stamp``: sec + nanosec, and the like)."""
    by: dict[str, set[str]] = {}
    for k in keys:
        by.setdefault(_parent(k), set()).add(_leaf(k))
    return {p for p, leaves in by.items() if p and any(pair == leaves for pair in _STAMP_PAIRS)}


def _lengths(col: np.ndarray) -> np.ndarray | None:
    """Per-message lengths of a numeric sequence column (2-D numeric or ragged), else None."""
    if col.ndim == 2 and _number(col):
        return np.full(len(col), col.shape[1])
    if col.dtype == object and col.ndim == 1 and len(col):
        out = np.empty(len(col), np.int64)
        for i, x in enumerate(col.tolist()):
            if not isinstance(x, (list, tuple, np.ndarray)):
                return None
            a = np.asarray(x)
            if a.size and not _number(a):
                return None
            out[i] = a.size
        return out
    return None


def _topic_base(topic: str) -> str:
    """A signal name's prefix from its topic: the whole topic, or its last two parts when long
    (``/husky_velocity_controller/odom``: ``husky_velocity_controller_odom`` is 30 characters: kept)."""
    parts = [p for p in topic.strip("/").split("/") if p]
    whole = "_".join(parts)
    return whole if len(whole) <= 30 or len(parts) < 2 else "_".join(parts[-2:]) if len("_".join(parts[-2:])) <= 30 \
        else parts[-1]


class _Topic:
    """The candidates of one topic, built field by field."""

    def __init__(self, facts: TopicFacts, cols: Columns) -> None:
        self.facts, self.cols = facts, cols
        self.base = _topic_base(facts.topic)
        self.t = cols.get("log_time_ns", np.zeros(0, np.int64))
        self.period = period_ns(self.t)  # as the run computes it, once per topic
        self.out: list[Candidate] = []
        self.time_fields: list[str] = []
        self.stamps: set[str] = set()
        self.names: dict[str, list[str]] = {}
        self.more = 0  # candidates past PER_TOPIC, counted, not built
        self.skipped: Counter[str] = Counter()

    def spec(self, key: str, *, held: bool, **extra: object) -> dict[str, object]:
        spec: dict[str, object] = {"topic": self.facts.topic, "field": key, **extra}
        unit = unit_of(self.facts.schema, key)
        if unit:
            spec["unit"] = unit
        if (held or self.facts.one_shot) and self.sampled(key, by_name="names" in extra):
            spec["hold"] = True
        return spec

    def sampled(self, key: str, *, by_name: bool) -> bool:
        """Whether the alignment rule samples ``key`` (within its topic's periods) rather than
        holding it, judged on the values the run will align (a selection by name: float64)."""
        values = np.zeros(0)
        if not by_name:
            try:
                values = field_values(self.cols, key).values
            except FieldError:
                pass
        rule = alignment_rule(self.t, state=is_state(values), latched=self.facts.latched, period=self.period)
        return rule.kind == "sampled"

    def add(self, role: str, name_parts: tuple[str, ...], spec: dict[str, object], comment: str,
            values: list[str] | None = None, ndim: int = 1) -> None:
        if len(self.out) >= PER_TOPIC:
            self.more += 1
            return
        parts = [q for part in name_parts for q in part.split(".")]
        short = [q for i, q in enumerate(parts) if i == 0 or q != parts[i - 1]]  # pose.pose.position: pose_position
        self.out.append(Candidate(ident(self.base, *short), self.facts.topic, role, spec, comment, values or [], ndim))

    def constant(self, col: np.ndarray) -> bool:
        v = col[np.isfinite(col)] if _float(col) else col
        return bool(v.size == 0 or np.all(v == v[0])) if col.ndim == 1 else bool(v.size == 0 or np.all(v == v[:1]))


def candidates(facts: TopicFacts, cols: Columns) -> TopicCandidates:
    """The signal candidates of one decoded topic (see the module docstring), at most
    :data:`PER_TOPIC` (the first ones in the message's order; the rest are counted)."""
    top = _Topic(facts, cols)
    keys = [k for k in cols if k != "log_time_ns" and k.isprintable()]  # a template cannot name the others
    top.stamps = _stamp_prefixes(keys)
    used: set[str] = set()
    _by_name(top, keys, used)
    _structs(top, keys, used)
    for key in keys:
        if key not in used:
            _field(top, key, cols[key])
    return TopicCandidates(top.out, sorted(top.stamps), top.time_fields, top.more, top.names)


def _by_name(top: _Topic, keys: list[str], used: set[str]) -> None:
    """Sequences indexed by a name array of the same message (JointState), element by element."""
    for names_key in keys:
        rows = string_rows(top.cols[names_key])
        if rows is None or not any(rows):
            continue
        used.add(names_key)
        joints = list(dict.fromkeys(n for r in dict.fromkeys(rows) for n in r if n))
        if not joints:
            continue
        top.names[names_key] = joints
        n_names = np.fromiter((len(r) for r in rows), np.int64, len(rows))
        parent = _parent(names_key)
        for key in keys:
            if key == names_key or _parent(key) != parent or key in used:
                continue
            lengths = _lengths(top.cols[key])
            if lengths is None or not lengths.any() or np.mean(lengths == n_names) < 0.9:
                continue
            used.add(key)
            held = top.cols[key].dtype == bool
            for i, j in enumerate(joints):
                if len(top.out) >= PER_TOPIC:  # counted, not built (a name array may hold thousands)
                    top.more += len(joints) - i
                    break
                top.add("joint", (key, j), top.spec(key, held=held, names=names_key, select=j),
                        f"{key} of {shown(j)}, by name")


def _structs(top: _Topic, keys: list[str], used: set[str]) -> None:
    """Structs of floats as vectors (x, y, z) or orientations (x, y, z, w)."""
    by: dict[str, list[str]] = {}
    for k in keys:
        if k not in used and "." in k:
            by.setdefault(_parent(k), []).append(k)
    for prefix, leaves in by.items():
        if prefix in top.stamps:
            used.update(leaves)
            continue
        cols = [top.cols[k] for k in leaves]
        if not (2 <= len(leaves) <= VECTOR_MAX and all(c.ndim == 1 and _float(c) for c in cols)):
            continue
        if any(_time_named(k) for k in leaves):
            continue
        names = [_leaf(k) for k in leaves]
        used.update(leaves)
        if names == ["x", "y", "z", "w"]:
            top.add("orientation", (prefix,), top.spec(prefix, held=False),
                    f"{prefix}: quaternion (x, y, z, w); its _angle: how far it turned from the first sample", ndim=2)
            continue
        same = all(top.constant(c) for c in cols)
        top.add("constant" if same else "vector", (prefix,), top.spec(prefix, held=False),
                f"{prefix}: ({', '.join(names)})" + (" constant" if same else ""), ndim=2)


def _field(top: _Topic, key: str, col: np.ndarray) -> None:
    if _parent(key) in top.stamps:
        return
    leaf = _leaf(key)
    if leaf in ("frame_id", "child_frame_id", "seq") or "covariance" in leaf:
        return
    if col.ndim == 1 and _number(col) and (_time_named(key) or runs_with_clock(col, top.t)):
        top.time_fields.append(key)
        return
    if col.ndim == 1 and col.dtype == bool:
        top.add("state", (key,), top.spec(key, held=True), f"{key}: flag")
        return
    if col.ndim == 1 and _number(col):
        _number_field(top, key, col)
        return
    if col.ndim == 2 and _float(col) and 1 <= col.shape[1]:
        if 2 <= col.shape[1] <= VECTOR_MAX and not top.constant(col):
            top.add("vector", (key,), top.spec(key, held=False), f"{key}: {col.shape[1]} numbers", ndim=2)
        else:
            top.add("other", (key,), top.spec(key, held=False),
                    f"{key}: {col.shape[1]} number{'s' if col.shape[1] != 1 else ''} per message; its _0: the first", ndim=2)
        return
    if col.ndim == 1 and col.dtype == object and len(col) and all(isinstance(x, str) for x in col.tolist()):
        _text_field(top, key, col)


def _number_field(top: _Topic, key: str, col: np.ndarray) -> None:
    finite = col[np.isfinite(col)] if _float(col) else col
    if not finite.size:
        return
    if top.constant(col):
        v = finite[0].item()
        top.add("constant", (key,), top.spec(key, held=False), f"{key}: constant {f'{v:.6g}' if isinstance(v, float) else v}")
        return
    if not _float(col):
        distinct = np.unique(finite)
        if distinct.size <= STATE_VALUES:
            top.add("state", (key,), top.spec(key, held=True),
                    f"{key}: a state, values {', '.join(str(v) for v in distinct.tolist())}")
            return
    top.add("measure", (key,), top.spec(key, held=False), f"{key} ({col.dtype})")


def _text_field(top: _Topic, key: str, col: np.ndarray) -> None:
    counts = Counter(col.tolist())
    values = [v for v, _ in counts.most_common()]
    changes = int(np.count_nonzero(col[1:] != col[:-1]))
    few = 2 <= len(values) <= PHASE_VALUES
    if few and changes * PHASE_RUN <= len(col) and not top.facts.infrastructure:
        top.add("phase", (key,), top.spec(key, held=True),
                f"{key}: text, a phase: {', '.join(shown(v, 32) for v in values)}", values)
    elif len(values) == 1:
        top.add("text", (key,), top.spec(key, held=True), f"{key}: text, constant {shown(values[0], 40)}")
    else:
        top.add("text", (key,), top.spec(key, held=True), f"{key}: text, {len(values)} distinct values")

