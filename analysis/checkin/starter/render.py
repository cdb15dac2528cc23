"""The starter template's text: every section from the survey and the choices, each name quoted
by :mod:`analysis.checkin.starter.text`, and bounded (:data:`MAX_LISTED` topics at most)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from analysis.checkin.alignment import TOLERANCE_PERIODS
from analysis.checkin.starter.choose import Choice, Runs
from analysis.checkin.starter.facts import TopicFacts
from analysis.checkin.starter.survey import MAX_DECODED, Survey
from analysis.checkin.starter.text import comment, flow, ident, scalar, seconds, shown

#: at most this many topics left out of the starter are named in it (the rest are counted)
MAX_LISTED = 200
#: the reducers of each active signal's starter metrics
REDUCERS = ("p99", "median", "max")


def _rate(f: TopicFacts) -> str:
    if f.timing.period_ns is None:
        return f"{f.count} message{'s' if f.count != 1 else ''}"
    gaps = f", {f.timing.gaps} gap{'s' if f.timing.gaps != 1 else ''}" if f.timing.gaps else ""
    return f"{f.count} messages, every {seconds(f.timing.period_ns * 1e-9):g} s{gaps}"


def _signals(found: Survey, choice: Choice) -> list[str]:
    chosen = choice.chosen
    lines = ["signals:"]
    if any(got.stamps for got in found.candidates.values()):
        lines.append("  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).")
    for facts in found.decoded():
        got = found.candidates[facts.topic]
        if not got.candidates or (facts.infrastructure and not any(c in chosen for c in got.candidates)):
            continue
        extra = ""
        if got.stamps:
            extra += f"; stamped: {', '.join(shown(s, 40) for s in got.stamps)}"
        for key, names in got.names.items():
            listed = ", ".join(shown(n, 32) for n in names[:12]) + (f" (+{len(names) - 12} more)" if len(names) > 12 else "")
            extra += f"; {shown(key, 40)}: {listed}"
        if got.time_fields:
            extra += f"; time-like, not measurements: {', '.join(shown(t, 40) for t in got.time_fields[:6])}"
        lines.append(comment(f"  # {shown(facts.topic)} ({shown(facts.schema, 60)}; {_rate(facts)}){extra}"))
        for c in got.candidates:
            on = c in chosen
            lines.append(f"  {'' if on else '# '}{c.name}: {flow(c.spec)}   # {comment(c.comment)}")
            for name, spec in c.derived:
                lines.append(f"  {'' if on else '# '}{name}: {flow(spec)}")
        if got.more:
            lines.append(f"  # ... and {got.more} more fields of {comment(shown(facts.topic))}: `checkin info` lists them")
    return lines


def _left_out(found: Survey, choice: Choice) -> list[str]:
    lines: list[str] = []
    chosen = {c.topic for c in choice.chosen}
    empty = [f for f in found.decoded() if not found.candidates[f.topic].candidates
             or (f.infrastructure and f.topic not in chosen)]
    rest = found.left_out + [found.topics[t] for t in found.undecodable if t in found.topics]
    rest += empty
    if not rest:
        return lines
    lines += ["", f"  # Not in this starter: {len(rest)} topic(s). The {MAX_DECODED} most relevant topics (not infrastructure,",
              "  # spanning most of the log, steady, many messages) are read; these were left out or hold no signal.",
              "  # `checkin info LOG` lists every topic with its fields; add one as",
              "  #   my_signal: {topic: /the/topic, field: the.field}"]
    for f in rest[:MAX_LISTED]:
        why = found.undecodable.get(f.topic)
        if not f.nameable:
            why = "its name holds control characters: a template cannot name it"
        elif f.blob:
            why = "an image, cloud or map: no signal"
        elif f in empty and f.infrastructure:
            why = "ROS infrastructure (transforms, log, parameters): not a measurement"
        elif f in empty:
            why = "no field a signal can be made of"
        lines.append(comment(f"  #   {shown(f.topic)} ({shown(f.schema, 60)}; {_rate(f)})" + (f": {shown(why, 160)}" if why else "")))
    if len(rest) > MAX_LISTED:
        lines.append(f"  #   ... and {len(rest) - MAX_LISTED} more")
    return lines


def _runs(runs: Runs, found: Survey) -> list[str]:
    where = "the logs are outside the project: an absolute path" if Path(runs.path).is_absolute() else \
        "relative to the project folder (where .checkin/ is)"
    lines = ["runs:", f"  path: {scalar(runs.path)}            # {where}", f"  glob: {scalar(runs.glob)}"]
    if runs.record is not None:
        shown_keys = ", ".join(shown(k, 32) for k in runs.keys)
        lines.append(f"  metadata: {scalar(runs.record)}   # {comment('keys seen: ' + shown(shown_keys, 200))}")
        lines.append("  variant_key: variant")
        if "seed" in runs.keys:
            lines.append("  seed_key: seed")
        if runs.regimes:
            seen = "; ".join(f"{shown(k, 32)} ({', '.join(shown(v, 24) for v in runs.keys[k])})" for k in runs.regimes)
            lines.append(f"  regime_keys: []            # {comment('candidates (values seen): ' + seen)}")
    else:
        others = f" (the logs' records: {', '.join(shown(n, 32) for n in found.metadata)})" if found.metadata else ""
        lines.append(comment(f"  # no metadata record names a variant{others}: each run's variant is its file name"))
        lines.append("  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them")
    lines.append(f"  incumbent: {scalar(runs.incumbent)}        # the variant every other one is compared with")
    return lines


def _metrics(choice: Choice) -> tuple[list[str], list[str], list[str]]:
    reduced = [c.reduced for c in choice.active]
    lines = ["metrics:"]
    for sig in reduced:
        for reducer in REDUCERS:
            lines.append(f"  {sig}_{reducer}: {{reducer: {reducer}, signal: {sig}}}")
    summary = [f"{s}_p99" for s in reduced[:4]]
    counted = choice.counted if not reduced else None
    if counted is not None:
        lines.append(f"  {counted.name}_count: {{reducer: count, signal: {counted.reduced}}}   # samples of the signal")
        summary = [f"{counted.name}_count"]
    figures = ["figures:"] + [f"  {sig}: {{kind: overlay, signal: {sig}}}" for sig in reduced[:3]]
    return lines, figures if len(figures) > 1 else ["figures: {}"], summary


def starter_text(paths: Sequence[Path], found: Survey, choice: Choice, runs: Runs, experiment: tuple[str, str]) -> str:
    """The starter's YAML (see :mod:`analysis.checkin.starter`)."""
    assert choice.clock is not None
    clock = choice.clock
    name, named_by = experiment
    notes = []
    if choice.constants_only:
        notes.append("# Nothing in these logs varies: the metrics below track constants (they still show a change night to night).")
    elif not choice.active:
        notes.append("# The logs hold no number a metric can reduce (text, states, ROS infrastructure only): the metric below")
        notes.append("# counts the samples of one field; add signals when the logs hold measurements.")
    listed = ", ".join(shown(p.name, 40) for p in paths[:3]) + (" ..." if len(paths) > 3 else "")
    lines = [
        comment(f"# A starter check-in template, written by `checkin init` from {len(paths)} log(s) ({listed})."),
        "# It loads and runs as written. Next: enable the signals you want (the commented ones), name",
        "# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).",
        "# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a",
        f"# tolerance: a measurement is sampled within {TOLERANCE_PERIODS:g} periods of its own topic (a longer silence is a",
        "# gap: no value there), text, flags, small integers and latched topics hold until they change, a",
        "# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,",
        "# a topic logged twice); give a signal `tolerance_s` only to override the rule.",
        *notes,
        "version: 1",
        f"experiment: {name}            # {comment(named_by)}",
        f"title: {scalar(name + ': nightly check-in')}",
        "",
        *_runs(runs, found),
        "",
        "alignment:",
        comment(f"  clock: {scalar(clock.topic)}   # {'steady, ' if clock.timing.steady else ''}{_rate(clock)}, "
                f"{clock.span_fraction:.0%} of its log"),
        "  method: previous",
        "",
        *_signals(found, choice),
        *_left_out(found, choice),
        "",
        "windows:",
        "  whole: {}",
    ]
    phase = choice.phase
    if phase is not None:
        window = ident(phase.values[0])
        window = f"phase_{window}" if window == "whole" else window
        lines.append(f"  {window}: {{signal: {phase.name}, equals: {scalar(phase.values[0])}}}   "
                     f"# {comment('values seen: ' + ', '.join(shown(v, 32) for v in phase.values))}")
    metrics, figures, summary = _metrics(choice)
    lines += ["", *metrics, "", *figures, "", "outputs:", "  root: logs", f"  summary: [{', '.join(summary)}]", "",
              "# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)",
              f"#   - {{id: my_claim, candidate: <variant>, improves: [{{metric: {summary[0] if summary else '<metric>'}, "
              "direction: lower}]}", ""]
    return "\n".join(lines)
