"""Trend figures: each metric's nightly level per variant across nights, one panel a metric.

The variants keep the overlays' styles (:func:`analysis.plots.overlay.assign_styles`: the
incumbent black and on top, the Okabe-Ito palette for the others); a step the history found
is a marker on its first night at the new level with a dotted line down the panel. Nights
without a usable value are gaps. Drawn on a bare :class:`matplotlib.figure.Figure` (no
pyplot state), PNG for screens and PDF for LaTeX, both deterministic for the same data.
"""
from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from analysis.fsutil import atomic_write_bytes
from analysis.plots.overlay import assign_styles


@dataclass(frozen=True)
class TrendLine:
    """One variant's level per night (NaN: no value that night), aligned with the request's nights."""

    variant: str
    y: np.ndarray


@dataclass(frozen=True)
class StepMark:
    """A step to mark: the variant, the index of its first night at the new level, a short label."""

    variant: str
    night: int
    label: str


@dataclass(frozen=True)
class TrendPanel:
    metric: str
    unit: str
    lines: tuple[TrendLine, ...]
    marks: tuple[StepMark, ...] = ()


@dataclass(frozen=True)
class TrendRequest:
    name: str
    title: str
    nights: tuple[str, ...]          # YYYY-MM-DD, oldest first
    incumbent: str
    panels: tuple[TrendPanel, ...]


#: at most this many night labels on an axis
MAX_TICKS = 6


def _figure(req: TrendRequest) -> Any:
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    n = len(req.panels)
    cols = 1 if n <= 1 else 2
    rows = max(1, math.ceil(n / cols))
    height = 1.0 + 2.0 * rows
    fig = Figure(figsize=(10.0, height), dpi=100)
    variants = list(dict.fromkeys(line.variant for p in req.panels for line in p.lines))
    styles = assign_styles(variants, req.incumbent)
    x = np.arange(len(req.nights))
    top = 1.0 - 0.62 / height   # room for the title and the legend above the panels
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.4 / height, top=top - 0.25 / height, hspace=0.5, wspace=0.22)
    axes = fig.subplots(rows, cols, squeeze=False)

    def night_label(value: float, _pos: object) -> str:
        i = int(round(value))
        return req.nights[i][5:] if 0 <= i < len(req.nights) and abs(value - i) < 1e-6 else ""

    handles: dict[str, Any] = {}
    for ax, panel in zip(axes.flat, req.panels, strict=False):
        for line in sorted(panel.lines, key=lambda ln: styles[ln.variant].zorder):
            st = styles[line.variant]
            single = np.isfinite(line.y) & ~np.isfinite(np.roll(line.y, 1)) & ~np.isfinite(np.roll(line.y, -1))
            (h,) = ax.plot(x, line.y, color=st.colour, ls=st.linestyle, lw=st.linewidth * 0.7, zorder=st.zorder,
                           marker="." if len(x) <= 60 or single.any() else None, ms=3)
            handles.setdefault(line.variant, h)
        ys = {line.variant: line.y for line in panel.lines}
        for mark in panel.marks:
            colour = styles[mark.variant].colour if mark.variant in styles else "#D55E00"
            ax.axvline(mark.night - 0.5, color=colour, ls=":", lw=1.0, zorder=1)
            y = ys.get(mark.variant)
            if y is not None and 0 <= mark.night < len(y) and np.isfinite(y[mark.night]):
                ax.plot([mark.night], [y[mark.night]], marker="v", ms=7, color=colour, zorder=9, ls="none")
        # a fixed title height: matplotlib's automatic title placement was a third of the drawing time
        ax.set_title(f"{panel.metric}" + (f" [{panel.unit}]" if panel.unit else ""), fontsize=9, y=1.0, pad=3)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(-0.5, max(len(x) - 0.5, 0.5))
        ax.xaxis.set_major_locator(MaxNLocator(nbins=MAX_TICKS, integer=True))
        ax.yaxis.set_major_locator(MaxNLocator(nbins=4))
        ax.xaxis.set_major_formatter(FuncFormatter(night_label))
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.set_visible(False)
        elif i < n - cols:  # the panel below shows the nights
            ax.tick_params(labelbottom=False)
    span = f"{req.nights[0]} .. {req.nights[-1]}" if req.nights else "no nights"
    fig.suptitle(f"{req.title}: {span} ({len(req.nights)} nights); \u25bc step", fontsize=10, y=1.0 - 0.08 / height,
                 va="top")
    if handles:
        order = [v for v in variants if v in handles]
        fig.legend([handles[v] for v in order], order, loc="upper center", bbox_to_anchor=(0.5, top + 0.2 / height),
                   ncol=min(len(handles), 6), fontsize=7, frameon=False)
    return fig


def render_trends(req: TrendRequest, out_dir: Path) -> tuple[Path, Path]:
    """Draw ``req`` and write ``<name>.png`` and ``<name>.pdf`` atomically into ``out_dir``."""
    fig = _figure(req)
    paths = []
    for ext, meta in (("png", {"Software": None}), ("pdf", {"CreationDate": None, "Producer": None, "Creator": None})):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, metadata=meta)
        paths.append(atomic_write_bytes(out_dir / f"{req.name}.{ext}", buf.getvalue()))
    return paths[0], paths[1]


def panels_of(metrics: Sequence[str], units: dict[str, str], lines: dict[str, list[TrendLine]],
              marks: dict[str, list[StepMark]]) -> tuple[TrendPanel, ...]:
    """One panel per metric, in order."""
    return tuple(TrendPanel(m, units.get(m, ""), tuple(lines.get(m, ())), tuple(marks.get(m, ()))) for m in metrics)
