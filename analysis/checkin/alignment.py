"""The alignment rule: how one topic signal is put on the clock, and why (docs/template.md,
"alignment"). One function, :func:`alignment_rule`, which the check-in's signals
(:mod:`analysis.checkin.signals`) align by and the starter template (``checkin init``) asks, so
the starter writes only what the rule alone would not give.

A sampled signal's tolerance is a few of its own topic's typical periods
(:data:`TOLERANCE_PERIODS`), never another topic's; a state (text, bool, an 8- or 16-bit
integer: phases, modes, flags) or a latched topic's value is held until it changes; a one-shot
topic (one log time) is a constant. The template overrides each. (Kept apart from the signals'
module, which imports the robot's kinematics: the starter needs the rule, not them.)
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from analysis.ingest.timing import GAP_FACTOR, typical_period

#: A sampled signal's default tolerance in its own topic's typical periods: as many as make a gap
#: (:data:`analysis.ingest.timing.GAP_FACTOR`, what ``checkin info`` and ``checkin init`` call one),
#: so a clock time finds no sample exactly where the topic has a gap.
TOLERANCE_PERIODS = GAP_FACTOR
#: How a topic signal is put on the clock: ``sampled`` (the nearest / previous / interpolated
#: sample, within a tolerance), ``state`` (the last value logged, held until it changes: a
#: phase, a mode, a flag, a latched topic), ``constant`` (a one-shot topic, one log time: its
#: value from the clock's first time on).
AlignKind = Literal["sampled", "state", "constant"]


@dataclass(frozen=True)
class AlignRule:
    """How one topic signal is aligned, and why (``why``: one line, e.g. ``5 x its typical
    period 100 ms``)."""

    kind: AlignKind
    method: str
    tolerance_ns: int | None     # None: no bound (a state held until it changes, a constant)
    period_ns: int | None        # the topic's typical period (None: fewer than two log times)
    why: str

    @property
    def tolerance_s(self) -> float | None:
        """The tolerance in seconds (None: no bound), as a template's ``tolerance_s`` writes it."""
        return None if self.tolerance_ns is None else self.tolerance_ns * 1e-9


def period_ns(t_src_ns: np.ndarray) -> int | None:
    """A topic's typical period: the time-weighted median of the intervals between its log times
    (:func:`analysis.ingest.timing.typical_period`, as ``checkin info`` reports it: two
    broadcasters a few ms apart do not halve it); None with fewer than two distinct times."""
    t = np.asarray(t_src_ns, dtype=np.int64)
    d = np.diff(t)
    if (d < 0).any():  # (the reader gives log times in order; stamps may not be)
        d = np.diff(np.sort(t))
    period = typical_period(d)
    return None if period is None else int(round(period))


def is_state(values: np.ndarray) -> bool:
    """A field that holds a state rather than a measurement: text, bool, or an integer of at
    most 16 bits (ROS enums, modes and levels are uint8 / int8; a wider integer may be a
    counter or encoder ticks, sampled like any number)."""
    v = np.asarray(values)
    if v.dtype == object or v.dtype == bool:
        return True
    return bool(np.issubdtype(v.dtype, np.integer) and v.dtype.itemsize <= 2)


#: Channel metadata that says a topic is latched: ROS 2 transient-local durability (rosbag2's
#: ``offered_qos_profiles``, numeric or by name), ROS 1's ``latching``.
_LATCHED_QOS = re.compile(r"durability:\s*(1|transient_local)\b")


def is_latched(channel_metadata: Mapping[str, str]) -> bool:
    """The recorder marked the channel latched (see :data:`_LATCHED_QOS`)."""
    if str(channel_metadata.get("latching", "")).strip() in ("1", "true", "True"):
        return True
    return bool(_LATCHED_QOS.search(str(channel_metadata.get("offered_qos_profiles", ""))))


def _ms(ns: int) -> str:
    return f"{ns * 1e-6:.4g} ms" if ns < 10_000_000_000 else f"{ns * 1e-9:.4g} s"


def alignment_rule(t_src_ns: np.ndarray, *, state: bool = False, latched: bool = False, align: str | None = None,
                   method: str = "previous", tolerance_s: float | None = None,
                   default_tolerance_s: float | None = None, hold: bool | None = None,
                   period: int | None | bool = False) -> AlignRule:
    """How a topic signal logged at ``t_src_ns`` is aligned on the clock: the one rule
    (docs/template.md, "alignment"), first match wins.

    1. ``tolerance_s`` (the signal's own): sampled, with that tolerance.
    2. ``hold: true``: a state.
    3. a single log time (a one-shot topic, ``/tf_static``): a constant, its value from the
       clock's first time on (unless ``hold: false``).
    4. a ``state`` field (:func:`is_state`) or a latched topic (unless ``hold: false``): held
       until it changes (``previous`` unless the signal's ``align`` says otherwise), no bound;
       before its first message it has no value.
    5. ``default_tolerance_s`` (the template's ``alignment.tolerance_s``): sampled, with it.
    6. sampled, within :data:`TOLERANCE_PERIODS` of the topic's own typical period (0 with
       fewer than two log times: only exact hits align).

    Args:
        t_src_ns: the topic's log (or stamp) times, any order.
        period: the topic's typical period when the caller has it (:func:`period_ns` of
            ``t_src_ns`` otherwise).
        state: the field holds a state (:func:`is_state` of its values).
        latched: the channel is latched (:func:`is_latched` of its metadata).
        align: the signal's own method, None when it names none.
        method: the template's method (``alignment.method``), for sampled signals.
        tolerance_s, default_tolerance_s, hold: the signal's ``tolerance_s``, the template's
            ``alignment.tolerance_s``, the signal's ``hold`` (None where not written).

    Returns:
        The :class:`AlignRule`; ``tolerance_s`` is what to write into a template for it.
    """
    period = period_ns(t_src_ns) if period is False else period
    sampled_method = align or method
    if tolerance_s is not None:
        return AlignRule("sampled", sampled_method, round(tolerance_s * 1e9), period, f"tolerance_s {tolerance_s:g} s")
    if hold is True:
        return AlignRule("state", align or "previous", None, period, "hold: true: held until it changes")
    if hold is None and period is None:
        return AlignRule("constant", "previous", None, period, "a one-shot topic (one log time): a constant")
    if hold is None and (state or latched):
        why = "a latched topic" if latched and not state else "a state"
        return AlignRule("state", align or "previous", None, period, f"{why}: held until it changes")
    if default_tolerance_s is not None:
        return AlignRule("sampled", sampled_method, round(default_tolerance_s * 1e9), period,
                         f"alignment.tolerance_s {default_tolerance_s:g} s")
    if period is None:
        return AlignRule("sampled", sampled_method, 0, None, "one log time: exact hits only")
    return AlignRule("sampled", sampled_method, round(TOLERANCE_PERIODS * period), period,
                     f"{TOLERANCE_PERIODS:g} x its typical period {_ms(period)}")
