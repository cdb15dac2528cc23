"""The check-in page: ``index.html`` in the check-in folder, one file people click.

Read from the check-in folder alone, through the contract (:func:`analysis.contract.folder.load_checkin`),
so ``checkin report --html`` rebuilds it any time: the verdict cards (``verdicts.json``), the
headline table (:mod:`analysis.contract.headline`, the one definition of a variant's value),
every overlay as an interactive plot (``figures/<name>.json``: the bands the PDF's overlays are
drawn from, :mod:`analysis.contract.traces`), each claim's distributions
(:mod:`analysis.views.distributions`, the report's panels), the night in the history
(``history.json`` and the experiment's trend figure), provenance, and links to the PDF and
the wiki pages. The plotting library (uPlot, ``templates/vendor/``) and the page's own script
are inlined: the page works offline from ``file://`` and from any static host.
"""
from __future__ import annotations

import base64
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from markupsafe import Markup

from analysis.contract.folder import Checkin, better_directions, load_checkin
from analysis.contract.headline import MARK_LEGEND, Headline, exclusion_note
from analysis.contract.history import HistoryNote, Step, load_history
from analysis.contract.layout import history_figures_dir, output_root_of
from analysis.contract.records import ContractError, MetricRecord, Verdict
from analysis.contract.traces import FigureTraces, load_traces
from analysis.fsutil import atomic_write_text
from analysis.inference.intervals import Interval
from analysis.plots import reference
from analysis.plots.overlay import INCUMBENT_COLOUR, Style
from analysis.provenance import stamp
from analysis.publish import html
from analysis.publish.numbers import better, change, change_interval, num, spread
from analysis.views.distributions import distribution_figure, in_signal_unit, styles

#: The page's file name in a check-in folder.
PAGE = "index.html"
#: Headline columns when the template names no summary metrics.
DEFAULT_COLUMNS = 8


@dataclass(frozen=True)
class Links:
    """What the page links to besides its own folder (absolute or relative to the working
    folder; the page links them relative to itself). ``trend_png`` is embedded, not linked."""

    report_pdf: Path | None = None
    wiki_pages: tuple[Path, ...] = ()
    history_index: Path | None = None
    trend_png: Path | None = None
    #: the last night of the trend figure's nights (the page says it when it is not the page's)
    trend_through: str | None = None
    #: why the page has no trend figure as of its night (it shows none then)
    trend_problem: str | None = None


def trend_through(png: Path) -> str | None:
    """The last night a trend figure was drawn through (its provenance sidecar, ``trends.json``)."""
    try:
        inputs = json.loads(png.with_suffix(".json").read_bytes())["inputs"]
        return str(inputs[-1]["night"])
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        return None


def default_links(checkin: Checkin) -> Links:
    """The links a check-in's own layout gives: its report's PDF, its experiment's history
    index, and the trend figure as of its night (its ``trend/``, :func:`analysis.history.night.night_trend`),
    when they exist (the wiki pages only the placer knows)."""
    pdf = checkin.report_dir / "report.pdf"
    root = output_root_of(checkin.path)
    history = history_figures_dir(root, checkin.experiment) if root is not None else None
    index = history / "index.html" if history is not None else None
    trend = checkin.paths.trend_dir / "trends.png"
    return Links(report_pdf=pdf if pdf.is_file() else None,
                 history_index=index if index is not None and index.is_file() else None,
                 trend_png=trend if trend.is_file() else None, trend_through=trend_through(trend))


def _href(target: Path, page_dir: Path) -> str:
    """``target`` relative to the page's folder, as a URL path."""
    rel = os.path.relpath(Path(target).absolute(), Path(page_dir).absolute())
    return "/".join(part for part in Path(rel).parts)


def regime_text(regime: Any) -> str:
    return ", ".join(f"{k}={v}" for k, v in dict(regime).items())


# --- verdicts --------------------------------------------------------------------------

def _verdict_card(v: Verdict) -> dict[str, Any]:
    return {
        "claim": v.claim_id, "verdict": v.verdict, "candidate": v.candidate, "incumbent": v.incumbent,
        "regime": regime_text(v.regime), "description": v.description,
        "deciding": v.reasons[0] if v.reasons else "", "reasons": list(v.reasons),
        "lenses": [{"name": lens.name, "status": lens.status, "reasons": list(lens.reasons)} for lens in v.lenses],
        "improvements": [{"metric": i.metric, "direction": i.direction, "incumbent": num(i.incumbent),
                          "candidate": num(i.candidate), "change": change(i.candidate, i.incumbent),
                          "ci": f"[{num(i.ci[0])}, {num(i.ci[1])}]" if i.ci else "n/a", "status": i.status,
                          "method": i.method or "no interval",
                          "min_effect": (f"{i.min_effect_text} = {num(i.min_effect)}" if i.min_effect_text
                                         else num(i.min_effect))} for i in v.improvements],
        "runs_needed": v.runs_needed, "min_runs": v.min_runs,
        "gates": [{"metric": g.metric, "op": g.op, "bound": num(g.threshold),
                   "relative": None if g.relative is None else f"{num(g.relative)} x incumbent {num(g.incumbent)}",
                   "value": num(g.value), "result": "not evaluated" if g.passed is None else "holds" if g.passed
                   else "FAILS"} for g in v.gates],
        "candidate_runs": list(v.candidate_runs), "incumbent_runs": list(v.incumbent_runs),
    }


# --- headline numbers ------------------------------------------------------------------

def _cell(h: Headline, ref: Headline | None, direction: str | None, incumbent: bool,
          moved: Interval | None) -> dict[str, Any]:
    """One headline cell, from the :class:`Headline` record alone: the value with its interval
    over the variant's runs, what it rests on (fewer runs than the variant has: weak), and the
    change against the incumbent with its interval (``moved``: paired by seed when it can be),
    called better or worse only when that interval excludes no change (the PDF's rule)."""
    interval = h.interval()
    cell: dict[str, Any] = {
        "value": num(h.value), "sort": h.value if h.value is not None and math.isfinite(h.value) else None,
        "spread": spread(h.value, None if interval is None else interval.half_width),
        "n": h.n, "n_runs": h.n_runs, "weak": h.n < h.n_runs, "mark": h.mark,
        "runs": [f"{r}: {num(x)}" for r, x in zip(h.runs, h.values, strict=True)], "change": None, "better": None}
    if not incumbent and ref is not None:
        cell["change"] = change_interval(h.value, ref.value, None if moved is None else moved.half_width)
        decided = moved is not None and not moved.low <= 0 <= moved.high
        cell["better"] = better(h.value, ref.value, direction) if decided else None
    return cell


def headline_table(checkin: Checkin, verdicts: Sequence[Verdict]) -> dict[str, Any]:
    """The summary metrics (a column each) of every variant (a row each, the incumbent first)."""
    names = checkin.metric_names
    metrics = [m for m in checkin.manifest.summary_metrics if m in names] or names[:DEFAULT_COLUMNS]
    dirs = better_directions(checkin, verdicts)
    info = {m.name: m for m in checkin.manifest.metrics}
    columns = [{"metric": m, "unit": checkin.unit(m), "direction": dirs.get(m),
                "description": info[m].description if m in info else ""} for m in metrics]
    rows = []
    heads: list[Headline] = []
    for v in checkin.variants:
        runs = checkin.runs_of(v)
        cells = []
        for m in metrics:
            ref = checkin.headline(checkin.incumbent, m) if checkin.incumbent in checkin.variants else None
            moved = None if v == checkin.incumbent or ref is None else checkin.change(v, m)
            heads.append(checkin.headline(v, m))
            cells.append(_cell(heads[-1], ref, dirs.get(m), v == checkin.incumbent, moved))
        rows.append({"variant": v, "incumbent": v == checkin.incumbent, "runs": len(runs),
                     "regime": "; ".join(sorted({regime_text(r.regime) for r in runs})),
                     "status": ", ".join(sorted({r.status for r in runs})), "cells": cells})
    return {"columns": columns, "rows": rows, "excluded": exclusion_note(heads), "legend": MARK_LEGEND}


# --- figures ---------------------------------------------------------------------------

def _style(st: Style | None) -> dict[str, Any]:
    if st is None:
        return {"colour": "#777777", "dash": False, "width": 1.2, "incumbent": False}
    return {"colour": st.colour, "dash": st.linestyle != "-", "width": st.linewidth,
            "incumbent": st.colour == INCUMBENT_COLOUR}


def _first(records: Sequence[MetricRecord], metric: str) -> MetricRecord | None:
    return next((m for m in records if m.metric == metric), None)


def reference_lines(checkin: Checkin, verdicts: Sequence[Verdict], traces: FigureTraces) -> list[dict[str, Any]]:
    """The figure's floors (its template lines) and every absolute gate bound that is a value of
    its signal in its window (a percentile's, an extreme's), labelled with its claim; each with
    the style the PDF draws it in (:mod:`analysis.plots.reference`)."""
    lines = [{"y": y, "label": label or f"y = {num(y)}", "kind": "floor", **reference.floor(k).to_dict()}
             for k, (y, label) in enumerate(traces.hlines)]
    gates: dict[tuple[str, str, float], list[str]] = {}
    for v in verdicts:
        for g in v.gates:
            rec = _first(checkin.metrics, g.metric)
            if (g.threshold is None or rec is None or rec.signal != traces.signal or rec.window != traces.window
                    or not in_signal_unit(rec.reducer) or not math.isfinite(g.threshold)):
                continue
            gates.setdefault((g.metric, g.op, g.threshold), []).append(v.claim_id)
    for k, ((metric, op, bound), claims) in enumerate(gates.items()):  # one line per bound, naming every claim it gates
        who = claims[0] if len(claims) == 1 else f"{len(claims)} claims: {', '.join(claims)}"
        lines.append({"y": bound, "label": f"gate {metric} {op} {num(bound)} ({who})", "kind": "gate",
                      **reference.gate(k).to_dict()})
    return lines


def _figure(checkin: Checkin, verdicts: Sequence[Verdict], palette: dict[str, Style], index: int,
            name: str) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The figure's frame (server-rendered) and its plot data (None: no data, the PNG instead)."""
    fig = checkin.figure(name)
    assert fig is not None
    frame: dict[str, Any] = {"index": index, "name": name, "title": fig.title, "caption": fig.description,
                             "window": fig.window, "png": None, "problem": None}
    if fig.data is None:
        frame["problem"] = "this check-in was written before the page's figure data (run the check-in again)"
        frame["png"] = html.png_data_url(fig.png) if fig.png else None
        return frame, None
    try:
        traces = load_traces(fig.data)
    except ContractError as err:
        frame["problem"] = str(err)
        frame["png"] = html.png_data_url(fig.png) if fig.png else None
        return frame, None
    frame["thinned"] = traces.thinned
    frame["cells"] = traces.cells
    data = {
        "index": index, "name": name, "ylabel": traces.ylabel, "xlabel": traces.xlabel, "yscale": traces.yscale,
        "window": traces.window, "spans": [list(s) for s in traces.spans], "t0": traces.t0, "t1": traces.t1,
        "cells": traces.cells, "seeds": traces.seeds, "lines": reference_lines(checkin, verdicts, traces),
        "bands": [{"variant": b.variant, "runs": list(b.runs), "seeds": list(b.seeds),
                   "regime": regime_text(next((r.regime for r in checkin.runs_of(b.variant)), {})),
                   "mid": _b64(b.mid), "lo": _b64(b.lo), "hi": _b64(b.hi), "lo_run": _b64(b.lo_run, "<i2"),
                   "hi_run": _b64(b.hi_run, "<i2"), **_style(palette.get(b.variant))} for b in traces.bands],
    }
    return frame, data


def _b64(a: Any, dtype: str = "<f4") -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode()


def _round(values: Any) -> list[float | None]:
    return [float(f"{x:.6g}") if math.isfinite(x) else None for x in map(float, values)]


def _distributions(checkin: Checkin, verdicts: Sequence[Verdict]) -> list[dict[str, Any]]:
    """Each claim's ECDF panels: the report's (:func:`~analysis.views.distributions.distribution_figure`)."""
    out = []
    for v in verdicts:
        spec = distribution_figure(checkin, v, {})
        if spec is None:
            continue
        panels = []
        for p in spec.panels:
            scale = p.xscale or _xscale([c.x for c in p.curves])
            panels.append({"title": p.title, "xlabel": p.xlabel, "xscale": scale,
                           "curves": [{"label": c.label, "colour": c.colour, "dash": c.linestyle != "-",
                                       "width": c.linewidth, "runs": c.runs, "samples": c.samples, "x": _round(c.x),
                                       "f": _round(c.f), "lo": _round(c.f_lo), "hi": _round(c.f_hi)} for c in p.curves],
                           "marks": [{"kind": m.kind, "x": m.x, "y": m.y, "label": m.label, "colour": m.colour,
                                      **(m.ref.to_dict() if m.ref else {})} for m in p.marks]})
        out.append({"claim": v.claim_id, "verdict": v.verdict, "panels": panels})
    return out


def _xscale(xs: Sequence[Any]) -> str:
    """The report's rule (:func:`analysis.plots.distribution._xscale`): log when every value is
    positive and they span 1000x."""
    live = [x for x in xs if len(x)]
    if not live:
        return "linear"
    lo, hi = min(float(x.min()) for x in live), max(float(x.max()) for x in live)
    return "log" if lo > 0 and hi / lo >= 1e3 else "linear"


# --- history ---------------------------------------------------------------------------

def _step(s: Step) -> dict[str, Any]:
    return {"night": s.night, "variant": s.variant, "metric": s.metric, "kind": s.kind,
            "before": num(s.before), "after": num(s.after), "change": change(s.after, s.before),
            "z": "inf" if not math.isfinite(s.z) else f"{s.z:.1f}",
            "changes": "; ".join(c.text() for c in s.changes) or "nothing recorded changed"}


def _history(note: HistoryNote | None, links: Links) -> dict[str, Any] | None:
    if note is None:
        return None
    return {"nights": note.nights, "night": note.night, "previous": note.previous_night, "rule": note.rule,
            "steps": [_step(s) for s in note.steps], "recent": [_step(s) for s in note.recent_steps],
            "changes": [c.text() for c in note.changes], "time": note.time,
            "trend": html.png_data_url(links.trend_png) if links.trend_png else None,
            "trend_through": links.trend_through, "trend_problem": links.trend_problem}


# --- the page --------------------------------------------------------------------------

def build_context(checkin: Checkin, links: Links, *, project: Path | None = None) -> dict[str, Any]:
    """Everything ``page.html.j2`` prints and the page's script draws, as plain data (the page's
    own provenance names ``project``'s commit, default the check-in's recorded one)."""
    m = checkin.manifest
    verdicts = list(checkin.verdicts or ())
    palette = styles(checkin)
    overlays = [f.name for f in checkin.figures if not f.zoom_of and not f.headline]
    frames, plots = [], []
    for i, name in enumerate(overlays):
        frame, data = _figure(checkin, verdicts, palette, i, name)
        frames.append(frame)
        if data is not None:
            plots.append(data)
    try:
        note = load_history(checkin.path)
        history_problem = None
    except ContractError as err:
        note, history_problem = None, str(err)
    here = checkin.path
    return {
        "title": m.title or m.experiment, "experiment": m.experiment, "night": m.date, "checkin_id": m.checkin_id,
        "incumbent": m.incumbent, "description": m.description, "started": m.started, "finished": m.finished,
        "tool_version": m.tool_version, "git_commit": m.git_commit, "problems": list(m.problems),
        "partial_accepted": m.partial_accepted, "regime_keys": list(m.regime_keys),
        "adjudicated": checkin.adjudication is not None,
        "adjudication": None if checkin.adjudication is None else {
            "id": checkin.adjudication.id, "time": checkin.adjudication.time, "rule": checkin.adjudication.rule},
        "verdicts": [_verdict_card(v) for v in verdicts],
        "headline": headline_table(checkin, verdicts),
        "figures": frames,
        "history": _history(note, links), "history_problem": history_problem,
        "links": {"pdf": _href(links.report_pdf, here) if links.report_pdf else None,
                  "wiki": [{"name": p.stem, "href": _href(p, here)} for p in links.wiki_pages],
                  "history": _href(links.history_index, here) if links.history_index else None},
        "provenance": {
            "template": m.template.to_dict(), "claims_file": m.claims_file.to_dict() if m.claims_file else None,
            "robot": m.robot.to_dict() if m.robot else None,
            "logs": [{"run": x.run, "variant": x.variant, "status": x.status, "sha256": x.sha256, "path": x.path}
                     for x in m.logs],
            "figures": [{"name": f.name, "pdf": f.sha256_pdf, "png": f.sha256_png, "data": f.sha256_data}
                        for f in m.figures],
            "cache": {"reused": m.cache.runs_reused, "computed": m.cache.runs_computed},
            "page": stamp(checkin.commit(project)),
        },
        "data": {"figures": plots, "distributions": _distributions(checkin, verdicts)},
    }


def render_page(context: dict[str, Any]) -> str:
    """The page's HTML: the template with the assets inlined and a policy that runs only them."""
    scripts = [html.asset(html.UPLOT_JS), html.asset(html.PAGE_JS)]
    css = html.asset(html.UPLOT_CSS) + "\n" + html.asset(html.PAGE_CSS)
    return html.render("page.html.j2", page=context, data_json=html.script_json(context["data"]),
                       uplot_js=Markup(scripts[0]), page_js=Markup(scripts[1]), css=Markup(css),
                       csp=html.csp(scripts, [css]))


def write_page(checkin_dir: Path, *, links: Links | None = None, project: Path | None = None) -> Path:
    """Write ``index.html`` into the check-in folder (atomically) and return its path.

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        links: what to link to (default :func:`default_links`).
        project: the project root, whose git commit the page's provenance names (default: the
            commit the check-in recorded).

    Raises:
        CheckinError: a bad check-in folder (:class:`ContractError`), a missing template or asset.
    """
    checkin = load_checkin(checkin_dir)
    context = build_context(checkin, links if links is not None else default_links(checkin), project=project)
    return atomic_write_text(checkin.paths.folder / PAGE, render_page(context))
