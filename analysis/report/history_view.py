"""The history of a check-in's night as the report and the wiki show it.

Both read the check-in's ``history.json`` (:func:`analysis.contract.history.load_history`,
written by the nightly after the history append) and nothing else:

- :func:`tex_context`: what ``templates/report_history.tex.j2`` prints on the report's first
  page (the steps found on this night with what changed, the steps of the nights just before,
  each headline metric since last night). Numbers are :class:`~analysis.report.render.TexSafe`
  from the report's filters; every other string is escaped by the LaTeX environment.
- :func:`md_context`: the one history line ``templates/evidence_history.md.j2`` adds to an
  evidence block, restricted to the block's variants and metrics; it carries no clock, so
  placing the same check-in twice writes the same bytes.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from analysis.contract.folder import Checkin
from analysis.contract.history import HistoryNote, MetricDelta, Step, load_history
from analysis.errors import CheckinError
from analysis.report.render import TexSafe, fmt_number, tex_num, tex_pct

#: Steps of the nights before shown on page 1 (the note keeps two weeks of them).
RECENT_SHOWN = 5
#: Variants per "since last night" table.
VARIANTS_PER_TABLE = 5


def _note(checkin: Checkin) -> tuple[HistoryNote | None, str | None]:
    try:
        return load_history(checkin.path), None
    except CheckinError as err:
        return None, str(err)


def _step_row(s: Step) -> dict[str, Any]:
    return {"variant": s.variant, "metric": s.metric, "unit": s.unit, "night": s.night, "kind": s.kind,
            "before": tex_num(s.before), "after": tex_num(s.after),
            "change": tex_pct(s.relative) if s.relative is not None else TexSafe("from 0"),
            "z": tex_num(s.z, 2), "nights_before": s.nights_before,
            "changes": [c.text() for c in s.changes] or ["nothing recorded changed"]}


def _since_tables(deltas: Sequence[MetricDelta], variants: Sequence[str]) -> list[dict[str, Any]]:
    by = {(d.metric, d.variant): d for d in deltas}
    metrics = list(dict.fromkeys(d.metric for d in deltas))
    units = {d.metric: d.unit for d in deltas}
    tables = []
    for i in range(0, len(variants), VARIANTS_PER_TABLE):
        chunk = list(variants[i:i + VARIANTS_PER_TABLE])
        rows = []
        for m in metrics:
            cells = []
            for v in chunk:
                d = by.get((m, v))
                if d is None:
                    cells.append({"value": TexSafe("--"), "change": TexSafe("")})
                    continue
                if d.value is not None and d.value == d.previous:
                    change = TexSafe("$\\pm0$")
                elif d.relative is not None:
                    change = tex_pct(d.relative)
                elif d.value is not None and d.previous == 0:
                    change = TexSafe("from 0")
                else:
                    change = TexSafe("new" if d.previous is None and d.value is not None else "--")
                cells.append({"value": tex_num(d.value), "change": change})
            rows.append({"metric": m, "unit": units[m], "cells": cells})
        tables.append({"columns": chunk, "rows": rows})
    return tables


def tex_context(checkin: Checkin) -> dict[str, Any] | None:
    """What the report's history section prints; None when the night is in no history."""
    note, error = _note(checkin)
    if note is None:
        return None if error is None else {"error": error}
    variants = list(dict.fromkeys(d.variant for d in note.since_last_night))
    return {
        "error": None, "night": note.night, "nights": note.nights, "experiment": note.experiment,
        "steps": [_step_row(s) for s in note.steps],
        "recent": [_step_row(s) for s in note.recent_steps[:RECENT_SHOWN]],
        "more_recent": max(0, len(note.recent_steps) - RECENT_SHOWN),
        "previous_checkin_id": note.previous_checkin_id, "previous_night": note.previous_night,
        "since": _since_tables(note.since_last_night, variants),
        "changes": [c.text() for c in note.changes],
        "variant_changes": [{"variant": v, "changes": [c.text() for c in cs]} for v, cs in note.variant_changes.items()],
        "rule": note.rule, "database": note.database, "inputs": len(note.inputs),
        "tool_version": note.tool_version, "git_commit": note.git_commit, "time": note.time,
    }


def md_context(checkin: Checkin, variants: Sequence[str], metrics: Sequence[str]) -> dict[str, Any] | None:
    """The history line of an evidence block showing ``variants`` (and ``metrics``, or all)."""
    note, _ = _note(checkin)
    if note is None or note.checkin_id != checkin.checkin_id:
        return None
    wanted = [s for s in note.steps if s.variant in variants and (not metrics or s.metric in metrics)]
    steps = []
    for s in wanted:
        rel = f"{s.relative:+.1%}" if s.relative is not None else "from 0"
        steps.append({"metric": s.metric, "variant": s.variant, "before": fmt_number(s.before),
                      "after": fmt_number(s.after), "relative": rel, "kind": s.kind,
                      "changes": [c.text() for c in s.changes] or ["nothing recorded changed"]})
    return {"nights": note.nights, "night": note.night, "experiment": note.experiment, "steps": steps,
            "scope": "these metrics" if metrics else "the summary metrics"}
