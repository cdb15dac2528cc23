"""Overlay figures: every variant of a mission on one axis, PNG for screens and PDF for LaTeX.

Figure kinds are a registry (:data:`FIGURE_KINDS`) of small functions named in the template.
Colours are assigned once per check-in by :func:`assign_styles` so a variant keeps its colour
in every figure; the incumbent is black and wider, drawn beneath the others so it stands out
without hiding them; variants flown in another regime than the incumbent's are dashed. The
palette is Okabe-Ito (colour-blind safe) with a wine red for an eighth variant instead of the
usual grey: grey is the floors' (:mod:`analysis.plots.reference`, which says how reference lines
are told from variants).

A variant is drawn once whatever its number of runs: its runs' envelopes (thinned in the
per-run workers, :mod:`analysis.plots.envelope`) are combined on one time grid into a median
line inside a light band from the lowest to the highest value any run reached (``seeds:
lines`` draws a thin line per run instead), so drawing grows with variants, not runs.

Figures are made at the report's text width (:data:`WIDTH_IN`), every text at least
:data:`MIN_PT` points, the legend below the axes in as many columns as fit (the report's
first-page copy, ``compact``: beside the axes, so the plot gets the figure's height): placed at
the text width, nothing is scaled down and nothing is dead space. When every variant has the
same number of runs, the legend says it once (its title) rather than in every entry. Any name prints literally
(:func:`analysis.plots.text.plain`). Output bytes are deterministic for the same data (no
timestamps in the PDF), so re-placing unchanged figures changes nothing.
"""
from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analysis.fsutil import atomic_write_bytes
from analysis.plots import reference
from analysis.plots.envelope import BUCKETS, Band, Envelope, aggregate, grid
from analysis.plots.text import plain, short_name, short_names

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure



def _compact_log_formatter() -> Any:
    """matplotlib's minor log-tick labels, but ``0.06`` rather than ``6 x 10^-2`` for the ticks
    it labels between decades (it labels them when the axis spans under about two decades):
    the scientific form is twice as wide and pushed the axis label past the figure's fixed left
    margin. Decades and values outside 1e-3..1e4 keep matplotlib's label."""
    import math

    from matplotlib.ticker import LogFormatterSciNotation

    class Compact(LogFormatterSciNotation):
        def __call__(self, x: float, pos: int | None = None) -> str:
            label = super().__call__(x, pos)
            if not label or not 1e-3 <= abs(x) < 1e4:
                return label
            exponent = math.log10(abs(x))
            return label if abs(exponent - round(exponent)) < 1e-9 else f"{x:g}"

    return Compact(labelOnlyBase=False)

def pyplot() -> Any:
    """matplotlib, headless, imported only when something is drawn (per-run workers that only
    thin traces never load it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

#: Okabe & Ito (2008) without black, which marks the incumbent, and with Tol's wine (#882255)
#: for the eighth colour where the palette is usually extended with grey: a grey variant was
#: taken for the grey floor it ran along (a targeting-off variant on the 0.025 floor).
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442", "#882255")
INCUMBENT_COLOUR = "#000000"

#: The report's text width (A4, 2 cm margins): figures are drawn at the size they are printed.
WIDTH_IN = 6.69
#: The smallest text in a figure, in points at that size.
MIN_PT = 8.0
#: Font sizes (points): ticks and legends, axis labels, titles.
TICK_PT, LABEL_PT, TITLE_PT = 8.0, 9.0, 9.5
#: Screen resolution of the PNG copies (the wiki's).
PNG_DPI = 150
#: Names longer than this are shortened in legends (the report lists them in full).
LEGEND_NAME = 28


@dataclass(frozen=True)
class Style:
    colour: str
    linestyle: str
    linewidth: float
    zorder: int


@dataclass(frozen=True)
class Series:
    """One run's envelope for one figure (thinned in its worker)."""

    variant: str
    run: str
    trace: Envelope


@dataclass(frozen=True)
class FigureRequest:
    name: str
    kind: str
    title: str
    ylabel: str
    yscale: str
    series: tuple[Series, ...]
    shade: tuple[tuple[float, float], ...] = ()
    shade_label: str = ""
    hlines: tuple[tuple[float, str], ...] = ()
    xlabel: str = "time [s]"
    seeds: str = "band"
    xlim: tuple[float, float] | None = None   # a zoom: only this time range
    compact: bool = False   # the report's first page: lower axes, no title (the caption says it)
    variants: tuple[str, ...] = field(default=())  # legend order (default: the incumbent first, then sorted)


def assign_styles(variants: Sequence[str], incumbent: str, dashed: Collection[str] = ()) -> dict[str, Style]:
    """One style per variant for the whole check-in (sorted names -> palette order).

    ``dashed``: variants drawn dashed (the check-in dashes those flown in another regime than
    the incumbent's); past the palette's length colours repeat, dashed. The incumbent is
    black, wider and beneath the others (lower ``zorder``).
    """
    styles: dict[str, Style] = {}
    others = sorted(v for v in set(variants) if v != incumbent)
    for i, name in enumerate(others):
        dash = name in dashed or i >= len(OKABE_ITO)
        styles[name] = Style(OKABE_ITO[i % len(OKABE_ITO)], "--" if dash else "-", 1.2, 4)
    if incumbent in set(variants):
        styles[incumbent] = Style(INCUMBENT_COLOUR, "--" if incumbent in dashed else "-", 2.0, 3)
    return styles


def legend_label(variant: str, runs: int, incumbent: bool, say_runs: bool = True, short: str | None = None) -> str:
    """A variant's legend entry: its (shortened) name (``short``: as the figure's
    :func:`short_names` shortened it apart from the others), ``incumbent`` when its name does
    not say so, and its run count when it has several and the legend's title does not say it
    for all (``say_runs`` false)."""
    label = short if short is not None else short_name(variant, LEGEND_NAME)
    extra = [x for x in ("incumbent" if incumbent and variant != "incumbent" else "",
                         f"{runs} runs" if runs > 1 and say_runs else "") if x]
    return plain(label + (f" ({', '.join(extra)})" if extra else ""))


def runs_title(runs: Sequence[int]) -> str:
    """The legend's title when every variant has the same number of runs, more than one
    (``5 runs a variant``); else ``""`` (each entry says its own)."""
    counts = set(runs)
    return f"{counts.pop()} runs a variant" if len(counts) == 1 and min(runs) > 1 else ""


def chars(width_in: float, pt: float) -> int:
    """How many characters of ``pt`` points fit in ``width_in`` inches (DejaVu Sans averages
    about 0.6 em a character; capitals and wide glyphs more, so this errs short)."""
    return max(8, int(width_in * 72 / (0.62 * pt)))


def wrap(text: str, width: int, lines: int = 2) -> str:
    """``text`` (already :func:`plain`) on at most ``lines`` lines of ``width`` characters."""
    parts = textwrap.wrap(text, width, break_long_words=True, break_on_hyphens=False) or [""]
    if len(parts) > lines:
        parts = parts[:lines]
        parts[-1] = short_name(parts[-1] + "  ", width)
    return "\n".join(parts)


def legend_layout(labels: Sequence[str]) -> tuple[int, int]:
    """(columns, rows) of a legend below the axes: as many columns as the longest label fits
    in the text width (a legend character ~0.55 em, a handle ~5 characters)."""
    if not labels:
        return 1, 0
    chars = WIDTH_IN * 72 / (0.55 * TICK_PT)
    longest = max(len(x) for x in labels)
    cols = max(1, min(5, int(chars // (longest + 6)), len(labels)))
    return cols, math.ceil(len(labels) / cols)


def _variant_order(req: FigureRequest, styles: dict[str, Style]) -> list[str]:
    present = list(dict.fromkeys(s.variant for s in req.series))
    if req.variants:
        return [v for v in req.variants if v in present] + [v for v in present if v not in req.variants]
    inc = [v for v in present if styles[v].colour == INCUMBENT_COLOUR]
    return inc + sorted(v for v in present if v not in inc)


def _bands(req: FigureRequest, order: Sequence[str]) -> dict[str, Band]:
    """One band per variant, every variant on the figure's one grid."""
    edges = grid([s.trace for s in req.series], BUCKETS)
    by_variant: dict[str, list[Envelope]] = {}
    for s in req.series:
        by_variant.setdefault(s.variant, []).append(s.trace)
    return {v: aggregate(by_variant[v], edges) for v in order}


def _positive(y: np.ndarray, log: bool) -> np.ndarray:
    return np.where(y > 0, y, np.nan) if log else y  # a log axis cannot show <= 0: gaps


def _span(bands: Sequence[Band], log: bool) -> tuple[float, float]:
    """The data's y range (log10 of it on a log axis), for what counts as a visible band."""
    vals = [a[np.isfinite(a) & ((a > 0) if log else True)] for b in bands for a in (b.lo, b.hi)]
    vals = [v for v in vals if v.size]
    if not vals:
        return 0.0, 1.0
    lo, hi = min(float(v.min()) for v in vals), max(float(v.max()) for v in vals)
    return (math.log10(lo), math.log10(hi)) if log else (lo, hi)


def _visible_band(b: Band, span: tuple[float, float], log: bool) -> np.ndarray:
    """Where the band is wider than 1/400 of the y range (about a line's width at print size)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if log:
            width = np.log10(np.where(b.hi > 0, b.hi, np.nan)) - np.log10(np.where(b.lo > 0, b.lo, np.nan))
            width = np.where(np.isnan(width) & (b.hi > 0), np.inf, width)  # the band reaches <= 0
        else:
            width = b.hi - b.lo
    return np.nan_to_num(width, nan=0.0) > (span[1] - span[0]) / 400


def _grow(mask: np.ndarray) -> np.ndarray:
    """``mask`` and each True point's neighbours (a one-point dip fills a visible wedge)."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    return out


def _zoom_ylim(ax: Axes, bands: Sequence[Band], xlim: tuple[float, float], log: bool) -> None:
    """Y limits from what the zoom shows (matplotlib scales to every point, seen or not)."""
    lo, hi = math.inf, -math.inf
    for b in bands:
        inside = (b.t_s >= xlim[0]) & (b.t_s <= xlim[1])
        for arr in (b.lo[inside], b.hi[inside], b.mid[inside]):
            vals = arr[np.isfinite(arr) & ((arr > 0) if log else True)]
            if vals.size:
                lo, hi = min(lo, float(vals.min())), max(hi, float(vals.max()))
    if not lo < hi:
        return
    if log:
        pad = (math.log10(hi) - math.log10(lo)) * 0.05
        ax.set_ylim(10 ** (math.log10(lo) - pad), 10 ** (math.log10(hi) + pad))
    else:
        pad = (hi - lo) * 0.05
        ax.set_ylim(lo - pad, hi + pad)


@dataclass(frozen=True)
class _Legend:
    handles: list[Any]
    labels: list[str]
    title: str


def _legend_entries(req: FigureRequest, styles: dict[str, Style], order: Sequence[str],
                    runs: dict[str, int]) -> _Legend:
    """The variants in ``order``, then the shaded window and the floors (each in its own
    reference style, :mod:`analysis.plots.reference`)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    title = runs_title([runs[v] for v in order])
    shorts = short_names(order, LEGEND_NAME)
    handles: list[Any] = []
    labels: list[str] = []
    for v in order:
        st = styles[v]
        handles.append(Line2D([], [], color=st.colour, ls=st.linestyle, lw=st.linewidth))
        labels.append(legend_label(v, runs[v], st.colour == INCUMBENT_COLOUR, say_runs=not title, short=shorts[v]))
    if req.shade:
        handles.append(Patch(color="#cccccc", alpha=0.5, lw=0))
        labels.append(plain(short_name(req.shade_label, 60)))
    for k, (_, label) in enumerate(req.hlines):
        if label:
            handles.append(Line2D([], [], **reference.floor(k).matplotlib()))
            labels.append(plain(short_name(label, 60)))
    return _Legend(handles, labels, title)


#: Legend keywords shared by both layouts (8 pt entries, no frame, a left-aligned title).
_LEGEND_KW: dict[str, Any] = {"fontsize": TICK_PT, "title_fontsize": TICK_PT, "alignment": "left", "frameon": False,
                              "borderaxespad": 0.0, "handlelength": 2.2, "columnspacing": 1.2}
#: Rows of a legend beside the first page's axes before it goes below them (its height then
#: passes the plot's by more than the x axis' labels).
BESIDE_ROWS = 14


def _beside(fig: Figure, legend: _Legend, left_in: float, right_in: float, bottom_in: float,
            axes_in: float) -> tuple[float, float]:
    """The legend in one column at the figure's right edge, top-aligned with the axes: the
    figure's height (the legend's, when taller than the axes and the x axis' labels) and the
    legend's width in inches, measured from its drawn text."""
    title = wrap(legend.title, 24) if legend.title else None
    # entries a little closer than below the axes (0.35 of the font, not 0.5): the demo's nine
    # variants and two reference lines then stand no taller than the plot and its x axis
    leg = fig.legend(legend.handles, legend.labels, loc="upper right", bbox_to_anchor=(1.0, 1.0), ncol=1,
                     title=title, labelspacing=0.35, **_LEGEND_KW)
    box = leg.get_window_extent()  # laid out with the figure's own renderer
    width_in, height_in = box.width / fig.dpi, box.height / fig.dpi
    fig.set_size_inches(WIDTH_IN, max(axes_in + bottom_in + 0.08, height_in + 0.1))
    leg.set_bbox_to_anchor((1.0 - right_in / WIDTH_IN, 1.0 - 0.04 / fig.get_size_inches()[1]))
    return fig.get_size_inches()[1], width_in


def _overlay(req: FigureRequest, styles: dict[str, Style]) -> Figure:
    # Fixed geometry, computed from the text it holds: tight_layout and a "best" legend search
    # were most of the drawing time, and the legend below (or beside) the axes hides no trace.
    plt = pyplot()
    order = _variant_order(req, styles)
    bands = _bands(req, order) if req.seeds == "band" else {}
    runs = {v: sum(1 for s in req.series if s.variant == v) for v in order}
    log = req.yscale == "log"
    legend = _legend_entries(req, styles, order, runs)
    title = "" if req.compact else wrap(plain(req.title), chars(WIDTH_IN - 0.9, TITLE_PT))
    title_in = (TITLE_PT * 1.35 * (title.count("\n") + 1) + 6) / 72 if title else 0.08
    axes_in, bottom_in, left_in, right_in = (1.5 if req.compact else 2.1), 0.48, 0.80, 0.15
    n_entries = len(legend.labels) + (1 + legend.title.count("\n") if legend.title else 0)
    if req.compact and legend.handles and n_entries <= BESIDE_ROWS:
        fig = plt.figure(figsize=(WIDTH_IN, axes_in + bottom_in + title_in), dpi=PNG_DPI)
        height, legend_w = _beside(fig, legend, left_in, 0.02, bottom_in, axes_in)
        axes_in = height - bottom_in - title_in
        ax = fig.add_axes((left_in / WIDTH_IN, bottom_in / height,
                           1 - (left_in + legend_w + 0.2) / WIDTH_IN, axes_in / height))
    else:
        cols, rows = legend_layout(legend.labels)
        rows += 1 + legend.title.count("\n") if legend.title and legend.handles else 0
        legend_in = rows * TICK_PT * 1.55 / 72 + (0.08 if rows else 0.0)
        height = title_in + axes_in + bottom_in + legend_in + 0.05
        fig = plt.figure(figsize=(WIDTH_IN, height), dpi=PNG_DPI)
        ax = fig.add_axes((left_in / WIDTH_IN, (legend_in + bottom_in) / height,
                           1 - (left_in + right_in) / WIDTH_IN, axes_in / height))
        if legend.handles:
            fig.legend(legend.handles, legend.labels, loc="lower left", bbox_to_anchor=(left_in / WIDTH_IN - 0.01, 0.01),
                       ncol=cols, title=legend.title or None, **_LEGEND_KW)
    for t0, t1 in req.shade:
        ax.axvspan(t0, t1, color="#cccccc", alpha=0.35, lw=0, zorder=0)
    span = _span(list(bands.values()), log)
    for v in order:
        st = styles[v]
        if req.seeds == "lines":
            for s in req.series:
                if s.variant == v:
                    ax.plot(s.trace.t_s, _positive(s.trace.y, log), color=st.colour, ls=st.linestyle,
                            lw=max(0.6, st.linewidth * 0.5), alpha=0.85, zorder=st.zorder)
            continue
        b = bands[v]
        wide = _visible_band(b, span, log)
        if wide.any():  # only where the band is wider than a line: smaller files, the same picture
            ax.fill_between(b.t_s, _positive(b.lo, log), _positive(b.hi, log), where=_grow(wide), color=st.colour,
                            lw=0.4, alpha=0.28 if st.colour != INCUMBENT_COLOUR else 0.18, zorder=st.zorder - 2)
        ax.plot(b.t_s, _positive(b.mid, log), color=st.colour, ls=st.linestyle, lw=st.linewidth, zorder=st.zorder)
    for k, (level, _) in enumerate(req.hlines):  # beneath the variants' lines: one lying on a floor stays whole
        ax.axhline(level, **reference.floor(k).matplotlib())
    ax.set_yscale(req.yscale)
    if log:  # a range of under two decades labels its minor ticks: as plain numbers, narrow enough for the margin
        ax.yaxis.set_minor_formatter(_compact_log_formatter())
    if req.xlim is not None:
        ax.set_xlim(*req.xlim)
        _zoom_ylim(ax, list(bands.values()), req.xlim, log)
    ax.set_xlabel(plain(short_name(req.xlabel, chars(WIDTH_IN - 1.0, LABEL_PT))), fontsize=LABEL_PT)
    ax.set_ylabel(wrap(plain(req.ylabel), chars(axes_in, LABEL_PT)), fontsize=LABEL_PT)
    ax.tick_params(labelsize=TICK_PT)
    ax.yaxis.get_offset_text().set_fontsize(TICK_PT)
    ax.xaxis.get_offset_text().set_fontsize(TICK_PT)
    if title:
        fig.text(left_in / WIDTH_IN, 1 - 3 / 72 / height, title, fontsize=TITLE_PT, ha="left", va="top")
    ax.grid(True, which="major", alpha=0.3)
    return fig


#: figure kind -> function(request, styles) -> matplotlib Figure
FIGURE_KINDS: dict[str, Callable[[FigureRequest, dict[str, Style]], Figure]] = {"overlay": _overlay}


def save(fig: Figure, out_dir: Path, name: str, kinds: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Write ``fig`` as ``<name>.<kind>`` atomically (deterministic bytes) and close it."""
    meta = {"png": {"Software": None}, "pdf": {"CreationDate": None, "Producer": None, "Creator": None}}
    paths = []
    try:
        for ext in kinds:
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, metadata=meta[ext], dpi=PNG_DPI)
            paths.append(atomic_write_bytes(out_dir / f"{name}.{ext}", buf.getvalue()))
    finally:
        pyplot().close(fig)
    return paths


def render(req: FigureRequest, styles: dict[str, Style], out_dir: Path, png: bool = True) -> tuple[Path | None, Path]:
    """Draw ``req`` and write ``<name>.png`` (unless ``png`` is false: a figure only the PDF
    report shows) and ``<name>.pdf`` atomically into ``out_dir``."""
    paths = save(FIGURE_KINDS[req.kind](req, styles), out_dir, req.name, ("png", "pdf") if png else ("pdf",))
    return (paths[0], paths[1]) if png else (None, paths[0])
