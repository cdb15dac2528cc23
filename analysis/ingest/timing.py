"""How steadily a topic was logged: its typical period, its gaps, how much of the log it spans.

The typical period is the **time-weighted median** of the intervals between consecutive log
times: the length of the interval that the typical instant of the stream lies in. Unlike the
plain median of the intervals it does not depend on how the messages of one cycle are
spread: a topic published by two broadcasters 0.4 ms apart every 16 ms has intervals of
0.4 ms and 15.6 ms, half each, whose plain median is either; nearly all of its time lies in
the 15.6 ms intervals, so that is its period, and none of its cycles is a gap. A burst of
messages at one instant (intervals of 0) weighs nothing.

A **gap** is an interval longer than :data:`GAP_FACTOR` typical periods. A stream is
**steady** when it has :data:`STEADY_MIN_MESSAGES` messages or more and at most
:data:`STEADY_GAP_FRACTION` of its span lies in gaps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a gap is an interval longer than this many typical periods
GAP_FACTOR = 5.0
#: a steady stream has at least this many messages ...
STEADY_MIN_MESSAGES = 10
#: ... and at most this fraction of its span in gaps
STEADY_GAP_FRACTION = 0.2


@dataclass(frozen=True)
class Timing:
    """One stream's timing (times in ns; ``None`` where fewer than two distinct times)."""

    count: int
    first_ns: int | None
    last_ns: int | None
    period_ns: float | None
    gaps: int
    longest_gap_ns: int | None
    longest_gap_at_ns: int | None
    gap_fraction: float

    @property
    def span_ns(self) -> int:
        return 0 if self.first_ns is None or self.last_ns is None else self.last_ns - self.first_ns

    @property
    def steady(self) -> bool:
        return (self.count >= STEADY_MIN_MESSAGES and self.period_ns is not None
                and self.gap_fraction <= STEADY_GAP_FRACTION)

    def to_gaps_dict(self) -> dict[str, int | float | None]:
        """The gaps as ``checkin info --json`` prints them."""
        return {"count": self.gaps, "longest_s": None if self.longest_gap_ns is None else self.longest_gap_ns * 1e-9,
                "at_ns": self.longest_gap_at_ns, "period_s": None if self.period_ns is None else self.period_ns * 1e-9}


def typical_period(intervals: np.ndarray) -> float | None:
    """The time-weighted median of ``intervals`` (ns, >= 0): the smallest interval such that the
    intervals up to it hold at least half the total time; None when the total is 0."""
    total = float(intervals.sum(dtype=np.float64)) if intervals.size else 0.0
    if total <= 0:
        return None
    d = np.sort(intervals)
    i = int(np.searchsorted(np.cumsum(d, dtype=np.float64), total / 2.0, side="left"))
    return float(d[min(i, d.size - 1)])


def timing(times: np.ndarray, factor: float = GAP_FACTOR) -> Timing:
    """The :class:`Timing` of the log times ``times`` (int64 ns, any order)."""
    n = int(times.size)
    if n == 0:
        return Timing(0, None, None, None, 0, None, None, 0.0)
    t = times if n < 2 or bool(np.all(times[1:] >= times[:-1])) else np.sort(times)
    first, last = int(t[0]), int(t[-1])
    if n < 3 or last <= first:
        return Timing(n, first, last, float(last - first) if last > first else None, 0, None, None, 0.0)
    d = np.diff(t)
    period = typical_period(d)
    if period is None:
        return Timing(n, first, last, None, 0, None, None, 0.0)
    big = np.flatnonzero(d > factor * period)
    if not big.size:
        return Timing(n, first, last, period, 0, None, None, 0.0)
    j = int(big[np.argmax(d[big])])
    in_gaps = float(d[big].sum(dtype=np.float64)) / float(last - first)
    return Timing(n, first, last, period, int(big.size), int(d[j]), int(t[j]), in_gaps)
