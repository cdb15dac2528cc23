"""What a log's signals lack, said as reasons of the run (not marks: ``damaged`` is for
damaged bytes only).

The per-run work (:func:`analysis.checkin.runwork.process_run`) computes metrics from whatever
a log holds; this module says, one reason each, where that differs from a recorder's normal
output, so nothing a number rests on goes unsaid. What it costs a number is that metric's
coverage (:attr:`analysis.contract.records.MetricRecord.coverage`), low below its threshold:

- a topic the template reads that has no messages at all (its signals are NaN throughout);
- messages logged out of order, or several at one log time (the signals sort them, and keep
  the last written of a repeated time: the counts say how many were superseded);
- logged values that are NaN or infinite (the reducers skip them; ``n_nonfinite`` per metric);
- clock samples where a signal had no source sample within tolerance (NaN there).

Each check is a small function in :data:`CHECKS`; :func:`signal_problems` runs them all.
:func:`signal_notes` says what a recorder's normal output may hold: clock samples before a
topic's first message or after its last, and elements selected by name that some messages
lack (a gripper joint that appears later, an empty ``effort: []``), NaN in those messages.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from analysis.checkin.signals import Signals
from analysis.errors import CheckinError
from analysis.ingest import Log
from analysis.schema.template import Template

#: (template, signals, log) -> reasons (one line each)
Check = Callable[[Template, Signals, Log], list[str]]


def _topic_signals(template: Template) -> dict[str, list[str]]:
    """Topic -> the template's signals read from it, in template order."""
    out: dict[str, list[str]] = {}
    for name, spec in template.signals.items():
        if spec.kind == "topic":
            out.setdefault(spec.source[0], []).append(name)
    return out


def empty_topics(template: Template, signals: Signals, log: Log) -> list[str]:
    """Topics the template reads whose channel holds no message."""
    out = []
    for topic, names in _topic_signals(template).items():
        try:
            n = len(log.log_times(topic))
        except CheckinError:
            continue  # a missing topic fails the run before this point
        if n == 0:
            out.append(f"topic {topic}: no messages in the log; signals {', '.join(names)} are NaN throughout")
    return out


def time_order(template: Template, signals: Signals, log: Log) -> list[str]:
    """Messages out of log-time order, and messages repeating a log time, per topic read."""
    out = []
    for topic in _topic_signals(template):
        try:
            back, repeated = log.time_order(topic)
        except CheckinError:
            continue
        if back:
            out.append(f"topic {topic}: {back} messages logged earlier than the message before them "
                       f"(out of order; sorted by log time)")
        if repeated:
            out.append(f"topic {topic}: {repeated} messages repeat a log time of an earlier one "
                       f"(the last written of each time is used, {repeated} superseded)")
    return out


def nonfinite(template: Template, signals: Signals, log: Log) -> list[str]:
    """Clock samples where a logged signal is NaN or infinite (not counting unaligned ones)."""
    out = []
    for names in _topic_signals(template).values():
        for name in names:
            v = np.asarray(signals.values.get(name))
            if v.dtype.kind != "f" or v.size == 0:
                continue
            finite = np.isfinite(v) if v.ndim == 1 else np.isfinite(v.reshape(len(v), -1)).all(axis=1)
            n = int(np.count_nonzero(~finite)) - int(signals.n_unaligned.get(name, 0)) \
                - int(signals.n_missing.get(name, 0))
            if n > 0:
                out.append(f"signal {name}: {n} clock samples hold NaN or infinite logged values "
                           f"(skipped by the reducers)")
    return out


def unaligned(template: Template, signals: Signals, log: Log) -> list[str]:
    """Clock samples between a logged signal's first and last aligned sample where it had no
    source sample within tolerance: holes in the log (those before its first message or after
    its last are :func:`signal_notes`)."""
    out = []
    for names in _topic_signals(template).values():
        for name in names:
            n = int(signals.n_unaligned.get(name, 0)) - int(signals.n_unaligned_edges.get(name, 0))
            if n:
                out.append(f"signal {name}: {n} clock samples had no source sample within tolerance (NaN)")
    return out


#: name -> check; reasons come out in this order
CHECKS: dict[str, Check] = {
    "empty_topics": empty_topics,
    "time_order": time_order,
    "nonfinite": nonfinite,
    "unaligned": unaligned,
}


def signal_problems(template: Template, signals: Signals, log: Log) -> list[str]:
    """Every reason of :data:`CHECKS` for one run's signals.

    Args:
        template: the loaded template (its topic signals are checked).
        signals: the run's :class:`~analysis.checkin.signals.Signals`.
        log: the opened :class:`~analysis.ingest.Log` (for message times and counts).

    Returns:
        One-line reasons, empty for a clean log.
    """
    return [reason for check in CHECKS.values() for reason in check(template, signals, log)]


def signal_notes(template: Template, signals: Signals) -> list[str]:
    """What a recorder's normal output holds and the run is not marked for: clock samples
    before a topic's first message or after its last, and elements selected by name that
    some messages lack.

    Args:
        template: the loaded template.
        signals: the run's signals.

    Returns:
        Lines such as ``signal q_grip: 'finger' missing in 1500 of 15000 messages of
        /joint_states (NaN there)``; empty when every selected element was there.
    """
    out = []
    edges = {name: n for name, n in signals.n_unaligned_edges.items()
             if n and template.signals[name].kind == "topic" and n < len(signals.t_s)}
    if edges:
        shown = ", ".join(f"{name} {n}" for name, n in edges.items())
        out.append(f"clock samples before a topic's first message or after its last (NaN there): {shown}")
    for name, spec in template.signals.items():
        missing = signals.missing_by_name.get(name)
        if not missing or not any(missing.values()):
            continue
        topic = spec.source[0]
        n = signals.n_messages.get(name, 0)
        parts = [f"'{k}' missing in {v} of {n} messages" for k, v in missing.items() if v]
        out.append(f"signal {name}: {', '.join(parts)} of {topic} (NaN there; {signals.n_missing.get(name, 0)} "
                   "clock samples)")
    return out
