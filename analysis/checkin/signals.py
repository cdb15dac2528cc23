"""Signals: the template's topic fields aligned on one clock, then the derived signals.

:func:`evaluate_signals` fetches each topic the template names once (all the fields it
needs), turns each topic signal's columns into values (:mod:`analysis.checkin.fields`: a leaf,
a struct as a vector, elements selected by name), aligns them on the clock topic's times (its
log times, or a stamp field) with :func:`align`, then computes the derived signals (diff,
norm, versine, column, stack, angle_between, angle_from_first) in dependency order. :func:`window_mask` turns a
:class:`~analysis.schema.template.WindowSpec` into a boolean mask over the clock.

Alignment rules (vectorized with ``np.searchsorted``):

- Source samples are first put in time order with a stable sort. Several samples at the
  same log time: the one written last wins (it is the value in effect from that time on).
- ``previous``: the last source sample at or before the clock time.
- ``nearest``: the closest source sample; a tie goes to the earlier one.
- ``linear``: interpolation between the samples either side of the clock time; exact hits
  take the sample itself; before the first / after the last sample the nearest one is used
  (no extrapolation). Bool and integer fields fall back to ``previous``.
- A clock time whose chosen sample (``previous``: the one before it; ``nearest`` and
  ``linear``: the nearest one) is further than the tolerance gives NaN and is counted in
  ``Signals.n_unaligned``.

Which tolerance, and whether a signal is bounded at all, is :func:`alignment_rule`'s to say,
one signal at a time (docs/template.md, "alignment"): a sampled signal's tolerance is a few of
its own topic's typical periods (:data:`TOLERANCE_PERIODS`), never another topic's; a state
(text, bool, an 8- or 16-bit integer: phases, modes, flags) or a latched topic's value is held
until it changes; a one-shot topic (one log time) is a constant. The template overrides each.

Values come out float64; bool fields stay bool, unless some clock times are unaligned, in
which case they become float64 1.0 / 0.0 / NaN (a bool cannot hold NaN). Strings (a
std_msgs/String phase) align with ``previous`` or ``nearest`` only (never interpolated) and
stay strings, ``None`` where unaligned.
"""
from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field

import numpy as np

from analysis.checkin.alignment import (
    AlignRule,
    alignment_rule,
    is_state,
    period_ns,
)
from analysis.checkin.fields import FieldError, field_values, leaves_of, stamp_ns
from analysis.checkin.recompute import recompute
from analysis.errors import CheckinError
from analysis.schema.reducers import get_reducer
from analysis.schema.template import SignalSpec, Template, TemplateError, WindowSpec

#: (topic, fields) -> arrays with "log_time_ns" and one key per field: ``Log.arrays``.
Fetch = Callable[[str, list[str]], dict[str, np.ndarray]]
#: (topics, {topic: fields}) -> {topic: arrays}, several topics in one pass: ``Log.read``.
ReadMany = Callable[[list[str], dict[str, list[str] | str | None]], dict[str, dict[str, np.ndarray]]]
TIME_KEY = "log_time_ns"


class SignalError(CheckinError):
    """A signal that cannot be built from a log: a missing topic or field, bad shapes, an empty window."""


@dataclass
class Signals:
    """Every template signal on the common clock.

    ``t_ns`` are the clock topic's log times (int64, sorted, unique); ``t_s`` the seconds since
    the first of them. ``values[name]`` is (N,) or (N, k). ``n_unaligned[name]`` counts the
    clock times where the signal (or, for a derived signal, any of its inputs) had no source
    sample within tolerance (``edges[name]`` marks those before its first aligned sample or after
    its last, ``n_unaligned_edges[name]`` counts them: a topic that starts later or ends earlier
    than the clock, which is no data rather than a hole);
    ``n_missing[name]`` those whose source message lacked an element
    selected by name (NaN there), with ``missing_by_name[name]`` the messages lacking each name.
    ``rules[name]`` is how a topic signal was aligned (:func:`alignment_rule`).
    """

    t_ns: np.ndarray
    t_s: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    n_unaligned: dict[str, int] = field(default_factory=dict)
    n_missing: dict[str, int] = field(default_factory=dict)
    missing_by_name: dict[str, dict[str, int]] = field(default_factory=dict)
    n_messages: dict[str, int] = field(default_factory=dict)
    n_unaligned_edges: dict[str, int] = field(default_factory=dict)
    edges: dict[str, np.ndarray] = field(default_factory=dict)
    rules: dict[str, AlignRule] = field(default_factory=dict)
    source: str = ""


_NO_BOUND = np.iinfo(np.int64).max


# --- alignment -------------------------------------------------------------------------

def _sorted_unique(t_src: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stable time order; of samples sharing a time, keep the last written."""
    if t_src.size > 1 and not np.all(t_src[1:] >= t_src[:-1]):
        order = np.argsort(t_src, kind="stable")
        t_src, values = t_src[order], values[order]
    if t_src.size > 1:
        last = np.empty(t_src.size, bool)
        np.not_equal(t_src[1:], t_src[:-1], out=last[:-1])
        last[-1] = True
        if not last.all():
            t_src, values = t_src[last], values[last]
    return t_src, values


def _previous(t: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx = np.searchsorted(t, tc, side="right") - 1
    has = idx >= 0
    dist = np.where(has, tc - t[np.clip(idx, 0, None)], np.iinfo(np.int64).max)
    return np.clip(idx, 0, None), dist


def _nearest(t: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    right = np.searchsorted(t, tc, side="left")
    lo = np.clip(right - 1, 0, t.size - 1)
    hi = np.clip(right, 0, t.size - 1)
    d_lo = np.abs(tc - t[lo])
    d_hi = np.abs(t[hi] - tc)
    pick_hi = d_hi < d_lo  # a tie goes to the earlier sample
    return np.where(pick_hi, hi, lo), np.where(pick_hi, d_hi, d_lo)


def _is_discrete(values: np.ndarray) -> bool:
    return values.dtype == bool or np.issubdtype(values.dtype, np.integer)


def align(t_src_ns: np.ndarray, values: np.ndarray, t_clock_ns: np.ndarray, method: str,
          tolerance_ns: int | None) -> tuple[np.ndarray, int]:
    """Resample ``values`` (sampled at ``t_src_ns``) at the clock times ``t_clock_ns``.

    Args:
        t_src_ns: source log times, int64, any order, duplicates allowed (see module docstring).
        values: (n,) or (n, k) numbers or bools, one row per source time.
        t_clock_ns: the clock times, int64, ascending.
        method: ``previous``, ``nearest`` or ``linear``.
        tolerance_ns: the largest distance to the chosen source sample, in ns (None: no bound).

    Returns:
        ``(aligned, n_unaligned)``: rows at the clock times (float64 with NaN where unaligned,
        or bool when the source is bool and every row aligned) and how many were unaligned.

    Raises:
        SignalError: an unknown method, non-numeric values, or lengths that do not match.
    """
    out, bad = align_mask(t_src_ns, values, t_clock_ns, method, tolerance_ns)
    return out, int(np.count_nonzero(bad))


def align_mask(t_src_ns: np.ndarray, values: np.ndarray, t_clock_ns: np.ndarray, method: str,
               tolerance_ns: int | None, *, backfill: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """:func:`align`, returning the boolean mask of unaligned clock times instead of their count.

    ``backfill``: clock times before the first source sample take that sample (a constant
    holds from the clock's first time on)."""
    if method not in _METHODS:
        raise SignalError(f"unknown alignment method '{method}'; valid: {', '.join(_METHODS)}")
    t_src = np.asarray(t_src_ns)
    values = np.asarray(values)
    tc = np.asarray(t_clock_ns, dtype=np.int64)
    if t_src.ndim != 1 or not np.issubdtype(t_src.dtype, np.integer):
        raise SignalError(f"log times must be a 1-D integer array (ns), got {t_src.dtype} of shape {t_src.shape}")
    t_src = t_src.astype(np.int64, copy=False)
    if values.ndim not in (1, 2) or values.shape[0] != t_src.size:
        raise SignalError(f"{t_src.size} log times but values of shape {values.shape} (one row per log time, 1-D or 2-D)")
    text = values.dtype == object and values.ndim == 1 and all(v is None or isinstance(v, str) for v in values)
    if not (text or values.dtype == bool or np.issubdtype(values.dtype, np.number)):
        raise SignalError(f"values of type {values.dtype} cannot be aligned (numbers, bools or strings only)")
    if text and method == "linear":
        raise SignalError("strings cannot be interpolated: align them with 'previous' or 'nearest'")
    shape = (tc.size,) + values.shape[1:]
    if t_src.size == 0:
        return (np.full(shape, None, dtype=object) if text else np.full(shape, np.nan)), np.ones(tc.size, bool)
    t, v = _sorted_unique(t_src, values)
    if method == "linear" and _is_discrete(v):
        method = "previous"
    if t.size == tc.size and np.array_equal(t, tc):  # logged on the clock itself: every method is identity
        out, dist = v, np.zeros(tc.size, np.int64)
    else:
        out, dist = _METHODS[method](t, v, tc)
    if backfill:
        first = tc < t[0]
        if first.any():
            out = out.copy()
            out[first] = v[0]
            dist = np.where(first, 0, dist)
    # no bound: unaligned only where there is no sample to hold (before the first one)
    bad = dist >= _NO_BOUND if tolerance_ns is None else dist > tolerance_ns
    if text:
        if bad.any():
            out = out.copy()
            out[bad] = None
    elif bad.any():
        out = out.astype(np.float64)
        out[bad] = np.nan
    elif out.dtype != bool:
        out = out.astype(np.float64, copy=False)
    return out, bad


def _align_previous(t: np.ndarray, v: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx, dist = _previous(t, tc)
    return v[idx], dist


def _align_nearest(t: np.ndarray, v: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx, dist = _nearest(t, tc)
    return v[idx], dist


def _align_linear(t: np.ndarray, v: np.ndarray, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    right = np.searchsorted(t, tc, side="right")  # first sample after tc
    lo = np.clip(right - 1, 0, t.size - 1)
    hi = np.clip(right, 0, t.size - 1)
    big = np.iinfo(np.int64).max
    d_lo = np.where(right >= 1, tc - t[lo], big)
    d_hi = np.where(right < t.size, t[hi] - tc, big)
    dist = np.minimum(d_lo, d_hi)
    # outside the sampled range lo == hi (the nearest sample); inside, interpolate. Weights
    # come from int64 differences, so ns-scale times keep their precision.
    span = t[hi] - t[lo]
    w = np.divide(tc - t[lo], span, out=np.zeros(tc.size), where=span > 0)
    w = np.where(right >= 1, w, 0.0)
    v = v.astype(np.float64, copy=False)
    if v.ndim == 2:
        w = w[:, None]
    v_lo = v[lo]
    return v_lo + w * (v[hi] - v_lo), dist


_METHODS: dict[str, Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]] = {
    "previous": _align_previous,
    "nearest": _align_nearest,
    "linear": _align_linear,
}


# --- derived signals -------------------------------------------------------------------

def _as_float(values: np.ndarray, spec: SignalSpec | None = None) -> np.ndarray:
    if values.dtype == object:
        name = f"signal '{spec.name}': " if spec else ""
        raise SignalError(f"{name}its input holds strings; {spec.kind if spec else 'this'} takes numbers")
    return values.astype(np.float64, copy=False)


def _diff(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    a, b = inputs
    if a.shape != b.shape:
        raise SignalError(f"signal '{spec.name}': diff of '{spec.inputs[0]}' {a.shape[1:] or 'scalar'} and "
                          f"'{spec.inputs[1]}' {b.shape[1:] or 'scalar'}: shapes differ")
    return _as_float(a, spec) - _as_float(b, spec)


def _norm(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    (x,) = inputs
    x = _as_float(x, spec)
    return np.abs(x) if x.ndim == 1 else np.sqrt(np.sum(x * x, axis=-1))


def _versine(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    return 1.0 - np.cos(_as_float(inputs[0], spec))


def _column(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    (x,) = inputs
    if x.ndim != 2:
        raise SignalError(f"signal '{spec.name}': column of '{spec.inputs[0]}', which is 1-D")
    if spec.index is None or spec.index >= x.shape[1]:
        raise SignalError(f"signal '{spec.name}': column {spec.index} of '{spec.inputs[0]}', which has "
                          f"{x.shape[1]} columns (0..{x.shape[1] - 1})")
    return x[:, spec.index]


def _stack(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    for name, x in zip(spec.inputs, inputs, strict=True):
        if x.ndim != 1:
            raise SignalError(f"signal '{spec.name}': stack of '{name}', which is {x.ndim}-D {x.shape[1:]}; "
                              "stack takes 1-D signals (pick columns with {column: [signal, i]})")
    return np.column_stack([_as_float(x, spec) for x in inputs])


def _quaternions(spec: SignalSpec, name: str, x: np.ndarray) -> np.ndarray:
    if x.ndim != 2 or x.shape[1] != 4:
        raise SignalError(f"signal '{spec.name}': '{name}' must be (N, 4) quaternions x y z w, got shape {x.shape}")
    q = _as_float(x, spec)
    with np.errstate(invalid="ignore", divide="ignore"):
        return q / np.linalg.norm(q, axis=1, keepdims=True)


def _angle_between(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    """The rotation angle (rad, 0..pi) taking orientation a to b: 2 atan2(|v|, |w|) of a* b
    (accurate near 0, where arccos of the dot product loses digits); q and -q are one rotation."""
    a, b = (_quaternions(spec, n, x) for n, x in zip(spec.inputs, inputs, strict=True))
    return _rotation_angle(a, b)


def _rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = (a[:, i] for i in range(4))
    bx, by, bz, bw = (b[:, i] for i in range(4))
    # conj(a) * b
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), np.abs(w))


def _angle_from_first(spec: SignalSpec, inputs: list[np.ndarray]) -> np.ndarray:
    """The rotation angle (rad, 0..pi) of each orientation from the run's first finite one (NaN
    throughout when there is none): how far an attitude turned since the start."""
    q = _quaternions(spec, spec.inputs[0], inputs[0])
    finite = np.flatnonzero(np.isfinite(q).all(axis=1))
    if not finite.size:
        return np.full(len(q), np.nan)
    return _rotation_angle(np.broadcast_to(q[finite[0]], q.shape), q)


#: kind -> fn(spec, input arrays) -> array
DERIVED: dict[str, Callable[[SignalSpec, list[np.ndarray]], np.ndarray]] = {
    "diff": _diff,
    "norm": _norm,
    "versine": _versine,
    "column": _column,
    "stack": _stack,
    "angle_between": _angle_between,
    "angle_from_first": _angle_from_first,
}


# --- evaluation ------------------------------------------------------------------------

def fields_per_topic(template: Template) -> dict[str, list[str]]:
    """Every topic the template reads and the fields (leaves or struct prefixes) it reads of
    each: values, names fields and stamp fields."""
    topics: dict[str, list[str]] = {template.alignment.clock: []}
    if template.alignment.time:
        topics[template.alignment.clock].append(template.alignment.time)
    for spec in template.signals.values():
        if spec.kind == "topic":
            topic, field_ = spec.source
            wanted = topics.setdefault(topic, [])
            for f in (field_, spec.names, spec.time):
                if f is not None and f not in wanted:
                    wanted.append(f)
    return topics


def _fetch_error(err: Exception, topics: str, source: str) -> SignalError:
    if isinstance(err, KeyError):
        return SignalError(f"{source}: {topics}: not found: {err.args[0] if err.args else topics}")
    if str(err).startswith(source):  # the reader already named the file (and the topic)
        return SignalError(str(err))
    return SignalError(f"{source}: {topics}: {err}")


def _fetch_all(fetch: Fetch, read: ReadMany | None, wanted: dict[str, list[str]],
               source: str) -> dict[str, dict[str, np.ndarray]]:
    """Every wanted topic's arrays, checked: one ``read`` call when given, else one fetch per topic."""
    def topic_fields(topic: str) -> str:
        return f"topic '{topic}' (fields {', '.join(wanted[topic]) or 'none'})"

    if read is not None:
        try:
            asked: dict[str, list[str] | str | None] = {topic: list(fields) for topic, fields in wanted.items()}
            got = read(list(wanted), asked)
        except SignalError:
            raise
        except (KeyError, CheckinError) as err:
            raise _fetch_error(err, "topics " + ", ".join(wanted), source) from err
    else:
        got = {}
        for topic, fields in wanted.items():
            try:
                got[topic] = fetch(topic, list(fields))
            except SignalError:
                raise
            except (KeyError, CheckinError) as err:
                raise _fetch_error(err, topic_fields(topic), source) from err
    for topic, fields in wanted.items():
        arrays = got.get(topic)
        if arrays is None:
            raise SignalError(f"{source}: {topic_fields(topic)}: not returned by the reader")
        if TIME_KEY not in arrays:
            raise SignalError(f"{source}: topic '{topic}': no '{TIME_KEY}' in the fetched arrays")
        for name in fields:
            if not leaves_of(arrays, name):
                have = ", ".join(k for k in arrays if k != TIME_KEY) or "none"
                raise SignalError(f"{source}: topic '{topic}' has no field '{name}' (fields: {have})")
    return got


def _times(arrays: dict[str, np.ndarray], stamp: str | None) -> np.ndarray:
    return np.asarray(arrays[TIME_KEY], dtype=np.int64) if stamp is None else stamp_ns(arrays, stamp)


def signal_rule(spec: SignalSpec, t_src_ns: np.ndarray, values: np.ndarray, template: Template, *,
                latched: bool = False, period: int | None | bool = False) -> AlignRule:
    """:func:`alignment_rule` for one topic signal of ``template`` with its logged values."""
    return alignment_rule(t_src_ns, state=is_state(values), latched=latched, align=spec.align,
                          method=template.alignment.method, tolerance_s=spec.tolerance_s,
                          default_tolerance_s=template.alignment.tolerance_s, hold=spec.hold, period=period)


def _topic_signal(spec: SignalSpec, arrays: dict[str, np.ndarray], t_ns: np.ndarray, template: Template,
                  sig: Signals, latched: bool, periods: dict[tuple[str, str | None], int | None]) -> tuple[np.ndarray, np.ndarray]:
    """One topic signal's values on the clock, and the clock samples without a source sample.

    Raises:
        FieldError, SignalError: the field cannot be read as asked or cannot be aligned.
    """
    _, field_ = spec.source
    got = field_values(arrays, field_, names=spec.names, select=spec.select, one=spec.select_one)
    t_src = _times(arrays, spec.time)
    key = (spec.source[0], spec.time)  # the signals of one topic share its times: one period
    if key not in periods:
        periods[key] = period_ns(t_src)
    rule = sig.rules[spec.name] = signal_rule(spec, t_src, got.values, template, latched=latched, period=periods[key])
    backfill = rule.kind == "constant"
    values, unaligned = align_mask(t_src, got.values, t_ns, rule.method, rule.tolerance_ns, backfill=backfill)
    if got.missing is not None:
        missing, _ = align_mask(t_src, got.missing, t_ns, rule.method, rule.tolerance_ns, backfill=backfill)
        sig.n_missing[spec.name] = int(np.count_nonzero(np.asarray(missing) == 1))
        sig.missing_by_name[spec.name] = dict(got.missing_by_name or {})
        sig.n_messages[spec.name] = int(len(t_src))
    return values, unaligned


def evaluate_signals(template: Template, fetch: Fetch, *, source: str = "", read: ReadMany | None = None,
                     latched: Collection[str] = ()) -> Signals:
    """Build every signal of ``template`` from one log.

    Args:
        template: the loaded template.
        fetch: ``(topic, fields) -> arrays`` (``Log.arrays``); each topic is fetched once.
        source: names the log in errors (its path).
        read: optional ``(topics, {topic: fields}) -> {topic: arrays}`` (``Log.read``): all
            topics in one call (one pass over the log's chunks) instead of one fetch each.
        latched: the topics the log's channels mark latched (:func:`is_latched`): held.

    Returns:
        :class:`Signals` on the clock topic's log times.

    Raises:
        SignalError: a missing topic or field, an empty clock, a field that is not numeric,
            shapes a derived signal cannot combine.
        TemplateError: a metric, figure or window names a signal that turns out 2-D,
            reported at its line of the template (see :func:`check_metric_shapes`).
    """
    source = source or "<log>"
    clock = template.alignment.clock
    fetched = _fetch_all(fetch, read, fields_per_topic(template), source)
    try:
        t_ns = np.unique(_times(fetched[clock], template.alignment.time))
    except FieldError as err:
        raise SignalError(f"{source}: clock topic '{clock}': {err}") from None
    if t_ns.size == 0:
        raise SignalError(f"{source}: clock topic '{clock}' has no messages")
    sig = Signals(t_ns=t_ns, t_s=(t_ns - t_ns[0]).astype(np.float64) * 1e-9, source=source)
    unaligned: dict[str, np.ndarray] = {}
    recomputed: dict[str, np.ndarray] = {}
    periods: dict[tuple[str, str | None], int | None] = {}
    for name, spec in template.signals.items():
        if spec.kind == "topic":
            topic, field_ = spec.source
            try:
                values, unaligned[name] = _topic_signal(spec, fetched[topic], t_ns, template, sig, topic in latched,
                                                        periods)
            except (SignalError, FieldError) as err:
                raise SignalError(f"{source}: signal '{name}' (topic '{topic}', field '{field_}'): {err}") from None
        elif spec.kind == "witness":
            try:
                values = _witnesses(template, sig, recomputed)[str(spec.witness)]
            except (CheckinError, KeyError) as err:
                raise SignalError(f"{source}: signal '{name}' (witness {spec.witness}): {err}") from None
            unaligned[name] = np.logical_or.reduce([unaligned[i] for i in spec.inputs])
        else:
            inputs = [sig.values[i] for i in spec.inputs]
            try:
                values = DERIVED[spec.kind](spec, inputs)
            except SignalError as err:
                raise SignalError(f"{source}: {err}") from None
            unaligned[name] = np.logical_or.reduce([unaligned[i] for i in spec.inputs])
        sig.values[name] = values
        sig.units[name] = spec.unit
        sig.n_unaligned[name] = int(np.count_nonzero(unaligned[name]))
        sig.edges[name] = _edges(unaligned[name])
        sig.n_unaligned_edges[name] = int(np.count_nonzero(sig.edges[name]))
    check_metric_shapes(template, sig)
    return sig


def _witnesses(template: Template, sig: Signals, done: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every witness quantity at every clock sample, recomputed once per log (``done`` holds it)."""
    if not done:
        assert template.witnesses is not None  # the template refuses witness signals without it
        done.update(recompute(template.witnesses, sig.values))
    return done


def _edges(bad: np.ndarray) -> np.ndarray:
    """The unaligned clock samples before the first aligned one and after the last. A signal
    with no aligned sample at all has no edges: it is missing throughout (an empty topic), and
    every one of its samples is counted as such."""
    good = np.flatnonzero(~bad)
    out = np.zeros(bad.size, bool)
    if good.size:
        out[:good[0]] = True
        out[good[-1] + 1:] = True
    return out


def check_metric_shapes(template: Template, signals: Signals) -> None:
    """Every signal a metric reduces, a figure draws or a window selects on must be 1-D, and
    metrics and figures need numbers (a string phase is for windows).

    The template alone cannot always tell (a logged field's shape and type are in the log), so
    this runs on each evaluated log and reports the problem as a template error at its line.

    Raises:
        TemplateError: at the metric's / figure's / window's ``signal`` line, saying the shape
            or the type.
    """
    users = [("metrics", name, m.signal, "reducers take", not get_reducer(m.reducer).text)
             for name, m in template.metrics.items()]
    users += [("figures", name, f.signal, "an overlay draws", True) for name, f in template.figures.items()]
    users += [("windows", name, w.signal, "a window selects on", False)
              for name, w in template.windows.items() if w.signal]
    for section, name, signal, what, numeric in users:
        values = signals.values[signal]
        if values.ndim != 1:
            err = template.doc.error((section, name, "signal"),
                                     f"signal '{signal}' is {values.ndim}-D {values.shape[1:]} in "
                                     f"{signals.source}; {what} 1-D signals: use "
                                     f"{{column: [{signal}, i]}} or {{norm: {signal}}}")
            raise TemplateError(str(err))
        if numeric and values.dtype == object:
            err = template.doc.error((section, name, "signal"),
                                     f"signal '{signal}' holds strings in {signals.source}; {what} numbers "
                                     "(a string signal selects a window: equals / in; of reducers, count and "
                                     "duration_s take one)")
            raise TemplateError(str(err))


def window_mask(signals: Signals, window: WindowSpec, *, source: str = "") -> np.ndarray:
    """The clock samples inside ``window``.

    ``signal`` + ``equals``: samples where the signal equals the value (NaN and unaligned
    strings never do); ``signal`` + ``in``: where it equals one of the values; ``signal``
    alone: where it is true / non-zero and finite; ``start_s`` / ``end_s``:
    ``start_s <= t_s < end_s`` (seconds since the clock's first sample). Parts combine as an
    intersection; a window with none of them is every sample.

    Raises:
        SignalError: the window's signal is missing or 2-D, a string compared with a number
            (or the reverse), or no sample is inside (naming ``source`` and the window).
    """
    where = source or signals.source or "<log>"
    mask = np.ones(signals.t_s.size, bool)
    if window.signal is not None:
        values = signals.values.get(window.signal)
        if values is None:
            raise SignalError(f"{where}: window '{window.name}': no signal '{window.signal}'")
        if values.ndim != 1:
            raise SignalError(f"{where}: window '{window.name}': signal '{window.signal}' is 2-D {values.shape}")
        wanted = (window.equals,) if window.equals is not None else window.in_
        if wanted is not None:
            _same_kind(values, wanted, window, where)
            mask &= np.isin(values, np.asarray(wanted, dtype=values.dtype if values.dtype == object else float))
        elif values.dtype == object:
            raise SignalError(f"{where}: window '{window.name}': signal '{window.signal}' holds strings: "
                              "say which with equals: <value> or in: [<values>]")
        elif values.dtype == bool:
            mask &= values
        else:
            mask &= np.isfinite(values) & (values != 0)
    if window.start_s is not None:
        mask &= signals.t_s >= window.start_s
    if window.end_s is not None:
        mask &= signals.t_s < window.end_s
    if not mask.any():
        raise SignalError(f"{where}: window '{window.name}' is empty ({_describe_window(window)} selects no sample "
                          f"of {signals.t_s.size}, t = 0..{signals.t_s[-1] if signals.t_s.size else 0:g} s)")
    return mask


def _same_kind(values: np.ndarray, wanted: tuple[float | str, ...], window: WindowSpec, where: str) -> None:
    text = values.dtype == object
    odd = [w for w in wanted if isinstance(w, str) != text]
    if odd:
        held, given = ("strings", "a number") if text else ("numbers", "a string")
        raise SignalError(f"{where}: window '{window.name}': signal '{window.signal}' holds {held} but the window "
                          f"asks for {given} ({odd[0]!r})")


def _value_text(v: float | str) -> str:
    return f"'{v}'" if isinstance(v, str) else f"{v:g}"


def _describe_window(window: WindowSpec) -> str:
    parts = []
    if window.signal is not None:
        if window.equals is not None:
            parts.append(f"{window.signal} == {_value_text(window.equals)}")
        elif window.in_ is not None:
            parts.append(f"{window.signal} in [{', '.join(_value_text(v) for v in window.in_)}]")
        else:
            parts.append(f"{window.signal} true")
    if window.start_s is not None or window.end_s is not None:
        lo = "" if window.start_s is None else f"{window.start_s:g} <= "
        hi = "" if window.end_s is None else f" < {window.end_s:g}"
        parts.append(f"{lo}t_s{hi}")
    return " and ".join(parts) or "everything"
