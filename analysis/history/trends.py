"""``checkin history``'s outputs: each metric per night as a table, trend figures, JSON.

:func:`report` computes the history of an experiment and its steps; :func:`write_figures`
draws the trend figure (a panel per metric, a line per variant, the steps marked) as
``<root>/history/<experiment>/trends.png`` and ``.pdf``, with the provenance sidecar
``trends.json`` (the check-ins each night came from with their manifests' sha256, the
figures' sha256, the rule, tool version, git commit, time); :func:`format_tables` and
:func:`as_json` are the terminal's and ``--json``'s views of the same numbers.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.contract.headline import runs_mark, with_mark
from analysis.contract.history import Step
from analysis.contract.layout import history_figures_dir
from analysis.contract.records import Json
from analysis.fsutil import atomic_write_bytes, clear_stale_temps, confined
from analysis.history import series
from analysis.history.detect import RULE, Rule
from analysis.history.series import History
from analysis.history.steps import find
from analysis.history.store import Store
from analysis.provenance import git_commit, sha256_bytes, sha256_file, stamp, tool_version

FIGURE_NAME = "trends"


@dataclass(frozen=True)
class HistoryReport:
    history: History
    steps: list[Step]
    database: Path
    figures: dict[str, Path]
    verdicts: dict[str, list[str | None]] = field(default_factory=dict)  # claim -> verdict per night
    commit: str = "unknown"  # the git commit its provenance names


def report(store: Store, experiment: str, *, metrics: Sequence[str] | None = None,
           variants: Sequence[str] | None = None, since: str | None = None, until: str | None = None,
           pin: str | None = None, rule: Rule = RULE, project: Path | None = None) -> HistoryReport:
    """The experiment's nights and steps (see :func:`analysis.history.series.load`: ``until``
    the last night, ``pin`` the check-in that stands for its night); its provenance names
    ``project``'s git commit (default: the one the newest night recorded)."""
    hist = series.load(store, experiment, metrics=metrics, variants=variants, since=since, until=until, pin=pin)
    commit = git_commit(project) if project is not None or not hist.nights else hist.latest.git_commit
    return HistoryReport(history=hist, steps=find(store, hist, rule), database=store.path, figures={},
                         verdicts=series.verdicts(store, hist), commit=commit)


def _provenance(rep: HistoryReport) -> dict[str, Json]:
    h = rep.history
    return {"experiment": h.experiment, "database": str(rep.database), "rule": RULE.text(),
            "inputs": [{"night": n.night, "checkin_id": n.checkin_id, "manifest": f"{n.key}/manifest.json",
                        "sha256": n.manifest_sha256} for n in h.nights],
            **stamp(rep.commit)}


#: Bump when the trend figure's drawing changes: it keys the figures (see :func:`figure_key`).
FIGURE_VERSION = "1"


def figure_key(rep: HistoryReport) -> str:
    """What the trend figure is drawn from: the nights' check-ins (manifest sha256), the metrics,
    variants and steps shown, the rule, the tool and :data:`FIGURE_VERSION`. The same key means
    the same figure, so it is not drawn again."""
    h = rep.history
    doc = {"inputs": [[n.night, n.key, n.manifest_sha256] for n in h.nights], "metrics": h.metrics,
           "variants": h.variants, "incumbent": h.incumbent, "steps": [s.to_dict() for s in rep.steps],
           "rule": RULE.text(), "tool": tool_version(), "figure": FIGURE_VERSION}
    return sha256_bytes(json.dumps(doc, sort_keys=True).encode())


def _drawn(side: Path, key: str) -> dict[str, Path] | None:
    """The figures of ``key`` when the sidecar says they were drawn from it and they are intact."""
    try:
        doc = json.loads(side.read_bytes())
        if doc.get("key") != key:
            return None
        png, pdf = side.with_name(doc["png"]), side.with_name(doc["pdf"])
        if sha256_file(png) == doc["sha256_png"] and sha256_file(pdf) == doc["sha256_pdf"]:
            return {"png": png, "pdf": pdf, "provenance": side}
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def _copied(drawn: dict[str, Path], out: Path) -> dict[str, Path]:
    """The figures ``drawn`` elsewhere from the same data, copied into ``out`` (not drawn again)."""
    out.mkdir(parents=True, exist_ok=True)
    for path in drawn.values():
        atomic_write_bytes(out / path.name, path.read_bytes())
    return {k: out / p.name for k, p in drawn.items()}


def write_figures(rep: HistoryReport, root: Path, out: Path | None = None) -> dict[str, Path]:
    """Draw the trend figure (PNG + PDF) and its provenance sidecar into ``out`` (default: the
    experiment's ``<root>/history/<experiment>/``); returns the paths.

    When the sidecar there (or, for another ``out``, the experiment's) says its figures were
    drawn from the same data (:func:`figure_key`) and their bytes still match, they are kept
    (copied) as they are. Call it holding the history's lock
    (:func:`analysis.history.store.open_store`): it clears the temp files of a killed drawing.
    """
    h = rep.history
    shared = history_figures_dir(root, h.experiment)
    out = shared if out is None else out
    confined(root, out, "history figures folder")  # a symlinked history/<experiment> never takes them elsewhere
    side = out / f"{FIGURE_NAME}.json"
    key = figure_key(rep)
    kept = _drawn(side, key)
    if kept is not None:
        return kept
    same = _drawn(shared / side.name, key) if out != shared else None
    if same is not None:
        return _copied(same, out)
    from analysis.plots.trend import StepMark, TrendLine, TrendRequest, panels_of, render_trends

    out.mkdir(parents=True, exist_ok=True)
    for ext in ("png", "pdf", "json"):  # what a killed drawing left (callers hold the history lock)
        clear_stale_temps(out / f"{FIGURE_NAME}.{ext}")
    index = {n.night: i for i, n in enumerate(h.nights)}
    lines = {m: [TrendLine(v, h.levels[v, m]) for v in h.variants if np.isfinite(h.levels[v, m]).any()]
             for m in h.metrics}
    marks: dict[str, list[StepMark]] = {}
    for s in rep.steps:
        marks.setdefault(s.metric, []).append(StepMark(s.variant, index[s.night], f"{s.variant} {s.night}"))
    req = TrendRequest(name=FIGURE_NAME, title=h.experiment, nights=tuple(n.night for n in h.nights),
                       incumbent=h.incumbent, panels=panels_of(h.metrics, h.units, lines, marks))
    png, pdf = render_trends(req, out)
    doc = {**_provenance(rep), "key": key, "png": png.name, "pdf": pdf.name, "sha256_png": sha256_file(png),
           "sha256_pdf": sha256_file(pdf), "metrics": h.metrics, "variants": h.variants,
           "steps": [s.to_dict() for s in rep.steps]}
    atomic_write_bytes(side, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
    return {"png": png, "pdf": pdf, "provenance": side}


def _num(value: float) -> str:
    return "--" if not math.isfinite(value) else f"{value:.4g}"


def format_tables(rep: HistoryReport) -> str:
    """Each metric per night: one row a night, a column a variant; ``*`` marks a step's first
    night, explained under the table."""
    h = rep.history
    out = [f"{h.experiment}: {len(h.nights)} night(s), {h.nights[0].night} .. {h.nights[-1].night}; "
           f"{len(h.variants)} variant(s); {len(rep.steps)} step(s); {rep.database}"]
    stepped = {(s.variant, s.metric, s.night) for s in rep.steps}
    width = max([len("night"), 10])
    for m in h.metrics:
        # each level with the headline's mark (k/n: it rests on fewer than the variant's runs)
        texts = {(v, i): with_mark(_num(float(h.levels[v, m][i])), runs_mark(int(h.counts[v, m][i]), int(h.runs[v, m][i])))
                 for v in h.variants for i in range(len(h.nights))}
        cols = [max([len(v), 10, *(len(texts[v, i]) for i in range(len(h.nights)))]) for v in h.variants]
        out.append("")
        out.append(f"{m}" + (f" [{h.units[m]}]" if h.units.get(m) else ""))
        out.append("  ".join(["night".ljust(width), *(v.rjust(c) for v, c in zip(h.variants, cols, strict=True))]))
        for i, n in enumerate(h.nights):
            cells = []
            for v, c in zip(h.variants, cols, strict=True):
                mark = "*" if (v, m, n.night) in stepped else " "
                cells.append((texts[v, i] + mark).rjust(c + 1))
            out.append("  ".join([n.night.ljust(width), *cells]).rstrip())
        for s in rep.steps:
            if s.metric == m:
                rel = f" ({s.relative:+.1%})" if s.relative is not None else ""
                what = "; ".join(c.text() for c in s.changes) or "nothing recorded changed"
                out.append(f"  * {s.kind} on {s.night} ({s.variant}): {_num(s.before)} -> {_num(s.after)}{rel}, "
                           f"z={s.z:.1f} over {s.nights_before} night(s) before; changed: {what}")
    if rep.verdicts:
        claims = list(rep.verdicts)
        cols = [max(len(c), 12) for c in claims]
        out += ["", "claims (verdict per night)",
                "  ".join(["night".ljust(width), *(c.rjust(w) for c, w in zip(claims, cols, strict=True))])]
        for i, n in enumerate(h.nights):
            cells = [(rep.verdicts[c][i] or "--").rjust(w) for c, w in zip(claims, cols, strict=True)]
            out.append("  ".join([n.night.ljust(width), *cells]).rstrip())
    return "\n".join(out)


def _finite(values: np.ndarray) -> list[float | None]:
    return [float(x) if math.isfinite(x) else None for x in values]


def as_json(rep: HistoryReport) -> dict[str, Json]:
    """The same numbers as :func:`format_tables`, with provenance."""
    h = rep.history
    return {
        **_provenance(rep),
        "nights": [n.night for n in h.nights], "checkins": [n.checkin_id for n in h.nights],
        "variants": h.variants, "incumbent": h.incumbent,
        "metrics": {m: {"unit": h.units.get(m, ""),
                        "values": {v: _finite(h.levels[v, m]) for v in h.variants},
                        "runs": {v: [int(k) for k in h.counts[v, m]] for v in h.variants},
                        "excluded": {v: [int(a - k) for a, k in zip(h.runs[v, m], h.counts[v, m], strict=True)]
                                     for v in h.variants}} for m in h.metrics},
        "steps": [s.to_dict() for s in rep.steps],
        "verdicts": rep.verdicts,
        "figures": {k: str(p) for k, p in rep.figures.items()},
    }
