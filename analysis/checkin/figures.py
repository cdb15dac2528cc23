"""Overlay figures: every variant of a mission on one axis, PNG for screens and PDF for LaTeX.

Figure kinds are a registry (:data:`FIGURE_KINDS`) of small functions named in the template.
Colours are assigned once per check-in by :func:`assign_styles` so a variant keeps its colour
in every figure; the incumbent is drawn black, thicker and on top; targeting-OFF runs are
dashed. The palette is Okabe-Ito (colour-blind safe). Output bytes are deterministic for the
same data (no timestamps in the PDF), so re-placing unchanged figures changes nothing.
"""
from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless, always
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.fsutil import atomic_write_bytes  # noqa: E402

#: Okabe & Ito (2008), without black, which marks the incumbent.
OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442", "#999999")
INCUMBENT_COLOUR = "#000000"
#: reference lines (floors): distinct from each other and from the variants' solid lines
_HLINE_STYLES = [("#D55E00", ":"), ("#0072B2", "-."), ("#009E73", (0, (1, 3)))]


@dataclass(frozen=True)
class Style:
    colour: str
    linestyle: str
    linewidth: float
    zorder: int


@dataclass(frozen=True)
class Series:
    """One run's trace for one figure (already decimated for drawing)."""

    variant: str
    run: str
    t_s: np.ndarray
    y: np.ndarray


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


def assign_styles(variants: Sequence[str], incumbent: str, regimes: dict[str, str] | None = None) -> dict[str, Style]:
    """One style per variant for the whole check-in (sorted names -> palette order)."""
    regimes = regimes or {}
    styles: dict[str, Style] = {}
    others = sorted(v for v in set(variants) if v != incumbent)
    for i, name in enumerate(others):
        dashed = regimes.get(name) == "off"
        styles[name] = Style(OKABE_ITO[i % len(OKABE_ITO)], "--" if dashed or i >= len(OKABE_ITO) else "-", 1.2, 2)
    if incumbent in set(variants):
        styles[incumbent] = Style(INCUMBENT_COLOUR, "--" if regimes.get(incumbent) == "off" else "-", 2.4, 5)
    return styles


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Keep each bucket's min and max so spikes (a singular-value collapse) survive thinning."""
    n = len(t)
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    edges = np.linspace(0, n, buckets + 1).astype(np.int64)
    keep = []
    yy = np.where(np.isfinite(y), y, np.nan)
    for a, b in zip(edges[:-1], edges[1:]):
        seg = yy[a:b]
        if b <= a:
            continue
        if np.all(np.isnan(seg)):
            keep.append(a)
            continue
        lo, hi = a + int(np.nanargmin(seg)), a + int(np.nanargmax(seg))
        keep.extend(sorted({lo, hi}))
    idx = np.asarray(keep, dtype=np.int64)
    return t[idx], y[idx]


def _overlay(req: FigureRequest, styles: dict[str, Style]) -> plt.Figure:
    fig, ax = plt.subplots(figsize=(7.5, 3.6), dpi=120)
    for t0, t1 in req.shade:
        ax.axvspan(t0, t1, color="#cccccc", alpha=0.35, lw=0, zorder=0,
                   label=req.shade_label if (t0, t1) == req.shade[0] else None)
    labelled: set[str] = set()
    for s in sorted(req.series, key=lambda s: styles[s.variant].zorder):
        st = styles[s.variant]
        y = np.asarray(s.y, dtype=float)
        if req.yscale == "log":
            y = np.where(y > 0, y, np.nan)  # a log axis cannot show <= 0; such samples are gaps
        ax.plot(s.t_s, y, color=st.colour, ls=st.linestyle, lw=st.linewidth, zorder=st.zorder,
                label=s.variant if s.variant not in labelled else None)
        labelled.add(s.variant)
    for (y, label), (colour, ls) in zip(req.hlines, _HLINE_STYLES * (1 + len(req.hlines) // len(_HLINE_STYLES))):
        ax.axhline(y, color=colour, ls=ls, lw=1.4, zorder=6, label=label or None)
    ax.set_yscale(req.yscale)
    ax.set_xlabel("mission time [s]")
    ax.set_ylabel(req.ylabel)
    ax.set_title(req.title, fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="best", framealpha=0.85)
    fig.tight_layout()
    return fig


#: figure kind -> function(request, styles) -> matplotlib Figure
FIGURE_KINDS: dict[str, Callable[[FigureRequest, dict[str, Style]], plt.Figure]] = {"overlay": _overlay}


def render(req: FigureRequest, styles: dict[str, Style], out_dir: Path) -> tuple[Path, Path]:
    """Draw ``req`` and write ``<name>.png`` and ``<name>.pdf`` atomically into ``out_dir``."""
    fig = FIGURE_KINDS[req.kind](req, styles)
    paths = []
    try:
        for ext, meta in (("png", {"Software": None}), ("pdf", {"CreationDate": None, "Producer": None, "Creator": None})):
            buf = io.BytesIO()
            fig.savefig(buf, format=ext, metadata=meta)
            paths.append(atomic_write_bytes(out_dir / f"{req.name}.{ext}", buf.getvalue()))
    finally:
        plt.close(fig)
    return paths[0], paths[1]
