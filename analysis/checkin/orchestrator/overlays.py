"""The check-in's overlays: every variant's runs of each figure signal on one axis.

The figure the template marks ``headline`` is also drawn lower and untitled for the report's
first page (``<figure>-page1``, its record ``headline``).

Styles are assigned once per check-in so a variant keeps its colour in every figure; a variant
flown in another regime than the incumbent's (any regime key differs) is dashed; the
incumbent's window spans shade the figure. A figure whose signal and shaded window are those
of a metric a claim names also gets a zoom onto that window (``<figure>-zoom``), which the
report shows beside the claim.

Beside each overlay's PNG and PDF goes its data for the HTML page (``<figure>.json``,
:mod:`analysis.contract.traces`): every variant's band on one time grid, made from the same
run envelopes by the same :func:`~analysis.plots.envelope.aggregate` the PDF's bands come from.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from analysis.checkin.runwork import RunResult
from analysis.contract.layout import CheckinPaths
from analysis.contract.records import FigureRecord
from analysis.contract.traces import PAGE_CELLS, FigureTraces, TraceBand, seeds_text, traces_document
from analysis.fsutil import atomic_write_bytes
from analysis.plots.envelope import Envelope, aggregate, grid
from analysis.plots.overlay import FigureRequest, Series, assign_styles, render
from analysis.provenance import sha256_file
from analysis.schema.template import FigureSpec, Template

#: The suffixes of a zoom's and of the report's first-page copy's figure names.
ZOOM = "-zoom"
PAGE1 = "-page1"


def _dashed(live: Sequence[RunResult], incumbent: str) -> set[str]:
    reference = next((r.run.regime for r in live if r.run.variant == incumbent), None)
    if reference is None:
        return set()
    return {r.run.variant for r in live if dict(r.run.regime) != dict(reference)}


def claimed_windows(template: Template) -> set[tuple[str, str]]:
    """(signal, window) of every metric the template's claims name (improves and gates)."""
    names = {i.metric for c in template.claims for i in c.improves} | {g.metric for c in template.claims for g in c.gates}
    return {(template.metrics[m].signal, template.metrics[m].window) for m in names if m in template.metrics}


def zoomed(template: Template) -> list[str]:
    """The figures that get a zoom: those whose signal and shade a claimed metric reduces."""
    wanted = claimed_windows(template)
    return [n for n, f in template.figures.items() if f.shade and (f.signal, f.shade) in wanted]


def _record(name: str, fig: FigureSpec, png: Path | None, pdf: Path, paths: CheckinPaths, variants: tuple[str, ...],
            zoom_of: str | None = None, headline: bool = False, data: Path | None = None) -> FigureRecord:
    return FigureRecord(name=name, png=None if png is None else paths.figure_file(png.stem, "png"),
                        pdf=paths.figure_file(pdf.stem, "pdf"), title=fig.title, signal=fig.signal,
                        sha256_png=None if png is None else sha256_file(png), sha256_pdf=sha256_file(pdf),
                        variants=variants, description=fig.description, headline=headline,
                        zoom_of=zoom_of, window=fig.shade,
                        data=None if data is None else paths.figure_file(data.stem, "json"),
                        sha256_data=None if data is None else sha256_file(data))


def figure_traces(name: str, fig: FigureSpec, live: Sequence[RunResult], order: Sequence[str],
                  spans: tuple[tuple[float, float], ...], cells: int = PAGE_CELLS) -> FigureTraces:
    """The page's data of figure ``name``: each variant's runs (in ``order``) as one band on the
    figure's one grid (``seeds: lines``: one band per run), from the runs' envelopes."""
    runs = [r for r in live if name in r.series]
    edges = grid([r.series[name] for r in runs], cells)
    groups: list[tuple[str, list[RunResult]]] = []
    for v in order:
        mine = [r for r in runs if r.run.variant == v]
        groups += [(v, [r]) for r in mine] if fig.seeds == "lines" else [(v, mine)] if mine else []
    bands = []
    for variant, members in groups:
        traces: list[Envelope] = [r.series[name] for r in members]
        band = aggregate(traces, edges, regrid_one=True)
        n = max(len(edges) - 1, 0)
        if len(band.t_s) != n:  # no run has a sample: an empty band on the grid
            nan = np.full(n, np.nan)
            band = replace(band, mid=nan, lo=nan, hi=nan, lo_run=np.full(n, -1, np.int32), hi_run=np.full(n, -1, np.int32))
        bands.append(TraceBand(variant, tuple(r.run.run for r in members), seeds_text([r.run.seed for r in members]),
                               band.mid, band.lo, band.hi, band.lo_run, band.hi_run))
    t0, t1 = (float(edges[0]), float(edges[-1])) if len(edges) else (0.0, 0.0)
    return FigureTraces(name=name, title=fig.title, signal=fig.signal, ylabel=fig.ylabel, xlabel=fig.xlabel,
                        yscale=fig.yscale, window=fig.shade, spans=spans, hlines=tuple(fig.hlines), seeds=fig.seeds,
                        t0=t0, t1=t1, cells=max(len(edges) - 1, 0),
                        thinned=any(r.series[name].thinned or len(r.series[name].t_s) > cells for r in runs),
                        bands=tuple(bands))


def draw_overlays(template: Template, results: Sequence[RunResult], figures_dir: Path) -> list[FigureRecord]:
    """Draw every figure of ``template`` (and the zooms of :func:`zoomed`) from the runs that
    were not failed, PNG and PDF, into ``figures_dir`` (the check-in's ``figures/``); returns
    their manifest records."""
    live = [r for r in results if r.run.status != "failed"]
    incumbent = template.runs.incumbent
    styles = assign_styles([r.run.variant for r in live], incumbent, _dashed(live, incumbent))
    reference = next((r for r in live if r.run.variant == incumbent), live[0] if live else None)
    paths = CheckinPaths(figures_dir.parent)
    zooms = set(zoomed(template))
    out = []
    for name, fig in template.figures.items():
        series = tuple(Series(r.run.variant, r.run.run, r.series[name]) for r in live if name in r.series)
        spans = tuple(reference.spans.get(fig.shade, ())) if reference and fig.shade else ()
        req = FigureRequest(name=name, kind=fig.kind, title=fig.title, ylabel=fig.ylabel, yscale=fig.yscale,
                            series=series, shade=spans, shade_label=f"{fig.shade} window" if fig.shade else "",
                            hlines=fig.hlines, xlabel=fig.xlabel, seeds=fig.seeds)
        variants = tuple(sorted({s.variant for s in series}))
        png, pdf = render(req, styles, figures_dir)
        order = [incumbent] * (incumbent in variants) + [v for v in variants if v != incumbent]
        data = atomic_write_bytes(figures_dir / f"{name}.json", traces_document(figure_traces(name, fig, live, order, spans)))
        out.append(_record(name, fig, png, pdf, paths, variants, data=data))
        if name in zooms and spans:
            zoom = replace(req, name=name + ZOOM, xlim=(spans[0][0], spans[-1][1]),
                           title=f"{fig.title} ({fig.shade} window)")
            zpng, zpdf = render(zoom, styles, figures_dir, png=False)  # the report's only: no PNG
            out.append(_record(name + ZOOM, fig, zpng, zpdf, paths, variants, zoom_of=name))
        if fig.headline:  # the first page's copy: lower, untitled (its caption says it)
            hpng, hpdf = render(replace(req, name=name + PAGE1, compact=True), styles, figures_dir, png=False)
            out.append(_record(name + PAGE1, fig, hpng, hpdf, paths, variants, headline=True))
    return out
