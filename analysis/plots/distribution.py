"""Distribution figures: the ECDF of a signal in a window for a claim's candidate and incumbent.

The per-run work keeps each run's samples of a metric's signal in its window as quantiles at
fixed levels (:class:`analysis.contract.records.DistributionRecord`); :func:`ecdf` turns one
run's quantiles back into its ECDF and :func:`pooled` a variant's runs into one (each run
weighted by its samples), with the band the runs span. :func:`draw` puts one panel per signal
and window on a figure at the report's text width, with the claim's statistics (a percentile
sits at its level, a fraction below a floor at the floor) and its gate bounds drawn on it.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from analysis.plots.overlay import LABEL_PT, TICK_PT, TITLE_PT, WIDTH_IN, chars, legend_layout, pyplot, wrap
from analysis.plots.reference import RefStyle
from analysis.plots.text import plain, short_name

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def ecdf(levels: Sequence[float], quantiles: Sequence[float] | np.ndarray, x: np.ndarray) -> np.ndarray:
    """The ECDF at ``x`` of a run whose quantile at ``levels[i]`` is ``quantiles[i]``: linear
    between the sketched points, right-continuous at a repeated value (a level shared by many
    samples counts them all), 0 below the minimum and 1 from the maximum on."""
    q = np.asarray(quantiles, dtype=float)
    p = np.asarray(levels, dtype=float)
    idx = np.searchsorted(q, x, side="right")
    out = np.empty(len(x))
    out[idx == 0] = 0.0
    out[idx >= len(q)] = 1.0
    mid = (idx > 0) & (idx < len(q))
    i = idx[mid]
    x0, x1, p0, p1 = q[i - 1], q[i], p[i - 1], p[i]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(x1 > x0, (x[mid] - x0) / (x1 - x0), 0.0)
    out[mid] = p0 + frac * (p1 - p0)
    return out


@dataclass(frozen=True)
class Curve:
    """One variant's pooled ECDF on a panel: ``x``, the pooled ``f``, the runs' range
    ``f_lo``..``f_hi``, its style and how many runs and samples it pools."""

    label: str
    colour: str
    linestyle: str
    linewidth: float
    x: np.ndarray
    f: np.ndarray
    f_lo: np.ndarray
    f_hi: np.ndarray
    runs: int
    samples: int


def pooled(levels: Sequence[float], runs: Sequence[tuple[Sequence[float], int]]) -> tuple[np.ndarray, np.ndarray,
                                                                                         np.ndarray, np.ndarray]:
    """``(x, f, f_lo, f_hi)``: the ECDF of every run's samples together (each run's ECDF
    weighted by its sample count) on the union of their quantiles, and the lowest and highest
    single-run ECDF at each x."""
    live = [(np.asarray(q, dtype=float), n) for q, n in runs if len(q) and n > 0]
    if not live:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    x = np.unique(np.concatenate([q for q, _ in live]))
    each = np.vstack([ecdf(levels, q, x) for q, _ in live])
    weights = np.asarray([n for _, n in live], dtype=float)
    return x, weights @ each / weights.sum(), each.min(axis=0), each.max(axis=0)


@dataclass(frozen=True)
class Mark:
    """Something a claim says, drawn on a panel: ``point`` at (x, y) (a variant's statistic, in
    its ``colour``), ``vline`` at x (a bound in the signal's unit), ``hline`` at y (a level or a
    fraction), each line in its reference style ``ref`` (:mod:`analysis.plots.reference`)."""

    kind: str
    x: float | None
    y: float | None
    label: str
    colour: str
    ref: RefStyle | None = None


@dataclass(frozen=True)
class Panel:
    title: str
    xlabel: str
    curves: tuple[Curve, ...]
    marks: tuple[Mark, ...] = ()
    xscale: str | None = None   # None: log when every value is positive and they span 1000x


@dataclass(frozen=True)
class DistributionFigure:
    title: str
    panels: tuple[Panel, ...]
    notes: tuple[str, ...] = field(default=())


def _xscale(panel: Panel) -> str:
    if panel.xscale:
        return panel.xscale
    xs = [c.x for c in panel.curves if len(c.x)]
    if not xs:
        return "linear"
    lo, hi = min(float(x.min()) for x in xs), max(float(x.max()) for x in xs)
    return "log" if lo > 0 and hi / lo >= 1e3 else "linear"


def _draw_panel(ax: Any, panel: Panel, width_in: float, height_in: float) -> None:
    scale = _xscale(panel)
    for c in panel.curves:
        if not len(c.x):
            continue
        x = c.x if scale == "linear" else np.where(c.x > 0, c.x, np.nan)
        if c.runs > 1:
            ax.fill_between(x, c.f_lo, c.f_hi, step=None, color=c.colour, alpha=0.2, lw=0)
        ax.plot(x, c.f, color=c.colour, ls=c.linestyle, lw=c.linewidth, zorder=3)  # above the reference lines
    for m in panel.marks:
        line = (m.ref or RefStyle(m.colour, (), 1.0)).matplotlib()
        if m.kind == "vline" and m.x is not None and (scale == "linear" or m.x > 0):
            ax.axvline(m.x, **line)
        elif m.kind == "hline" and m.y is not None:
            ax.axhline(m.y, **line)
        elif m.kind == "point" and m.x is not None and m.y is not None and (scale == "linear" or m.x > 0):
            ax.plot([m.x], [m.y], marker="o", ms=5, mfc="white", mec=m.colour, mew=1.4, ls="none", zorder=6)
    ax.set_xscale(scale)
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(wrap(plain(panel.title), chars(width_in, LABEL_PT)), fontsize=LABEL_PT, loc="left")
    ax.set_xlabel(plain(short_name(panel.xlabel, chars(width_in, LABEL_PT))), fontsize=LABEL_PT)
    ax.set_ylabel("fraction of samples", fontsize=LABEL_PT)
    ax.tick_params(labelsize=TICK_PT)
    ax.xaxis.get_offset_text().set_fontsize(TICK_PT)
    ax.grid(True, alpha=0.3)


def draw(fig_spec: DistributionFigure) -> Figure:
    """The figure: panels two a row at the text width, one legend below them."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    panels = fig_spec.panels
    cols = 1 if len(panels) == 1 else 2
    rows = max(1, math.ceil(len(panels) / cols))
    handles: list[Any] = []
    labels: list[str] = []
    seen: set[str] = set()
    for p in panels:
        for c in p.curves:
            if c.label not in seen:
                seen.add(c.label)
                handles.append(Line2D([], [], color=c.colour, ls=c.linestyle, lw=c.linewidth))
                labels.append(plain(c.label))
        for m in p.marks:
            if m.label and m.label not in seen:
                seen.add(m.label)
                if m.kind == "point":
                    handles.append(Line2D([], [], marker="o", ms=5, mfc="white", mec=m.colour, mew=1.4, ls="none"))
                else:
                    handles.append(Line2D([], [], **(m.ref or RefStyle(m.colour, (), 1.0)).matplotlib()))
                labels.append(plain(short_name(m.label, 70)))
    lcols, lrows = legend_layout(labels)
    # the title on up to two lines, never cut mid-phrase (a long claim id is shortened first)
    title = wrap(plain(fig_spec.title), chars(WIDTH_IN - 0.7, TITLE_PT), 2)
    panel_in, title_in = 2.15, (TITLE_PT * 1.4 * (title.count("\n") + 1) + 6) / 72
    legend_in = lrows * TICK_PT * 1.55 / 72 + 0.1
    height = title_in + rows * (panel_in + 0.05) + legend_in + 0.05
    fig = plt.figure(figsize=(WIDTH_IN, height), dpi=150)
    left, right, gap = 0.62, 0.22, 0.7
    width = (WIDTH_IN - left - right - gap * (cols - 1)) / cols
    axes_h = panel_in - 0.85  # room for the panel's title, tick labels and x label
    for i, p in enumerate(panels):
        row, col = divmod(i, cols)
        x0 = left + col * (width + gap)
        y0 = height - title_in - (row + 1) * (panel_in + 0.05) + 0.5
        ax = fig.add_axes((x0 / WIDTH_IN, y0 / height, width / WIDTH_IN, axes_h / height))
        _draw_panel(ax, p, width, axes_h)
    fig.text(left / WIDTH_IN, 1 - 3 / 72 / height, title, fontsize=TITLE_PT, ha="left", va="top")
    if handles:
        fig.legend(handles, labels, loc="lower left", bbox_to_anchor=(left / WIDTH_IN - 0.01, 0.01), ncol=lcols,
                   fontsize=TICK_PT, frameon=False, borderaxespad=0.0, handlelength=2.2, columnspacing=1.2)
    return fig
