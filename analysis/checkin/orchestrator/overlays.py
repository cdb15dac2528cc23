"""The check-in's overlays: every variant's runs of each figure signal on one axis.

The figure the template marks ``headline`` is also drawn lower and untitled for the report's
first page (``<figure>-page1``, its record ``headline``).

Styles are assigned once per check-in so a variant keeps its colour in every figure; a variant
flown in another regime than the incumbent's (any regime key differs) is dashed; the
incumbent's window spans shade the figure. A figure whose signal and shaded window are those
of a metric a claim names also gets a zoom onto that window (``<figure>-zoom``), which the
report shows beside the claim.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from analysis.checkin.runwork import RunResult
from analysis.contract.layout import CheckinPaths
from analysis.contract.records import FigureRecord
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
            zoom_of: str | None = None, headline: bool = False) -> FigureRecord:
    return FigureRecord(name=name, png=None if png is None else paths.figure_file(png.stem, "png"),
                        pdf=paths.figure_file(pdf.stem, "pdf"), title=fig.title, signal=fig.signal,
                        sha256_png=None if png is None else sha256_file(png), sha256_pdf=sha256_file(pdf),
                        variants=variants, description=fig.description, headline=headline,
                        zoom_of=zoom_of, window=fig.shade)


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
        out.append(_record(name, fig, png, pdf, paths, variants))
        if name in zooms and spans:
            zoom = replace(req, name=name + ZOOM, xlim=(spans[0][0], spans[-1][1]),
                           title=f"{fig.title} ({fig.shade} window)")
            zpng, zpdf = render(zoom, styles, figures_dir, png=False)  # the report's only: no PNG
            out.append(_record(name + ZOOM, fig, zpng, zpdf, paths, variants, zoom_of=name))
        if fig.headline:  # the first page's copy: lower, untitled (its caption says it)
            hpng, hpdf = render(replace(req, name=name + PAGE1, compact=True), styles, figures_dir, png=False)
            out.append(_record(name + PAGE1, fig, hpng, hpdf, paths, variants, headline=True))
    return out
