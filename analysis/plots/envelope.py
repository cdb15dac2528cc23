"""Thinning for drawing: a run's trace as an envelope, a variant's runs as one band.

A signal far denser than the figure's pixels is drawn as an envelope band (each time bucket's
minimum and maximum) with a line through it (the bucket's mean), so noise draws as a band
of its true width instead of a solid zigzag, and a one-sample collapse (an s_min_J dip) still
reaches the band's edge. :func:`envelope` does this once per run in the per-run worker
(numpy only, no matplotlib); :func:`aggregate` combines a variant's runs (seeds) on one time
grid into a median line and the min-max band around every run, so drawing costs grow with
variants, not runs.
"""
from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: Time buckets of a run's envelope (more than a full-width figure's pixels at screen size).
BUCKETS = 1000
#: A trace of at most this many samples is drawn as it is (a few points a pixel at print size).
RAW_MAX = 4 * BUCKETS


@dataclass(frozen=True)
class Envelope:
    """One run's trace thinned for drawing: per point its time ``t_s``, the line ``y`` (the
    bucket's mean of the finite samples) and the band ``lo``..``hi`` (the bucket's extremes).
    A trace short enough to draw as it is has ``lo`` and ``hi`` equal to ``y``."""

    t_s: np.ndarray
    y: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def thinned(self) -> bool:
        return not (np.array_equal(self.lo, self.y, equal_nan=True) and np.array_equal(self.hi, self.y, equal_nan=True))


def envelope(t_s: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> Envelope:
    """Thin ``(t_s, y)`` into at most ``buckets`` time buckets of equal width.

    A trace of at most ``4 * buckets`` samples (:data:`RAW_MAX`) is kept as it is. Otherwise each non-empty
    bucket gives one point: the mean time of its samples, the mean of its finite values, and
    their minimum and maximum (NaN for a bucket without a finite value: a gap). Buckets are of
    time, not of samples, so a gap in the log stays a gap. Non-finite values are never drawn.

    Args:
        t_s: sample times, increasing (the check-in's clock).
        y: values (n,).
        buckets: how many time buckets.
    """
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(y, dtype=float)
    v = np.where(np.isfinite(v), v, np.nan)
    if len(t) <= 4 * buckets or buckets < 1:
        return Envelope(t, v, v, v)
    span = t[-1] - t[0]
    if not span > 0:
        return Envelope(t[:1], v[:1], v[:1], v[:1])
    which = np.minimum(((t - t[0]) * (buckets / span)).astype(np.int64), buckets - 1)
    starts = np.flatnonzero(np.concatenate(([True], which[1:] != which[:-1])))
    counts = np.diff(np.append(starts, len(t)))
    finite = ~np.isnan(v)
    n_finite = np.add.reduceat(finite.astype(np.int64), starts)
    total = np.add.reduceat(np.where(finite, v, 0.0), starts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # buckets without a finite value
        lo, hi = np.fmin.reduceat(v, starts), np.fmax.reduceat(v, starts)
        mean = np.where(n_finite > 0, total / np.maximum(n_finite, 1), np.nan)
    times = np.add.reduceat(t, starts) / counts
    return Envelope(times, mean, lo, hi)


@dataclass(frozen=True)
class Band:
    """A variant's runs on one time grid: the median line over its runs and the band from the
    lowest to the highest value any run reached there; ``runs`` how many runs it holds.
    ``lo_run`` / ``hi_run``: per point, the index (into the traces given) of the run that
    reached ``lo`` / ``hi`` there (-1: none did, a gap), so a reader can say which seed dived."""

    t_s: np.ndarray
    mid: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    runs: int
    lo_run: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    hi_run: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))


def grid(traces: Sequence[Envelope], size: int = BUCKETS) -> np.ndarray:
    """``size`` cell edges spanning every trace (one grid for every variant of a figure)."""
    starts = [tr.t_s[0] for tr in traces if len(tr.t_s)]
    ends = [tr.t_s[-1] for tr in traces if len(tr.t_s)]
    if not starts:
        return np.zeros(0)
    t0, t1 = float(min(starts)), float(max(ends))
    if not t1 > t0:
        t1 = t0 + 1.0
    return np.linspace(t0, t1, size + 1)


def _which(values: np.ndarray, pick: str) -> np.ndarray:
    """Per column of ``values`` (runs x cells), the row of its min / max (-1: all NaN)."""
    filled = np.where(np.isnan(values), np.inf if pick == "min" else -np.inf, values)
    rows = np.argmin(filled, axis=0) if pick == "min" else np.argmax(filled, axis=0)
    return np.where(np.all(np.isnan(values), axis=0), -1, rows).astype(np.int32)


def aggregate(traces: Sequence[Envelope], edges: np.ndarray, *, regrid_one: bool = False) -> Band:
    """A variant's runs on one time grid: the median of the runs' lines and the band from the
    lowest to the highest value any run reached.

    One run is its own envelope, as it is (unless ``regrid_one``: then it is put on the grid
    like several, as the HTML page needs every variant of a figure on one time axis). Several
    runs are put on the cells of ``edges`` (:func:`grid`): each run's line is interpolated at
    the cell centres (within the run's time span; NaN outside it), its band edges too, widened
    to the extremes of the run's points inside the cell, so a one-point dip stays in the band
    whatever the grid. ``lo_run`` / ``hi_run`` index ``traces`` (empty ones included).
    """
    live = [(i, tr) for i, tr in enumerate(traces) if len(tr.t_s)]
    if len(live) == 1 and not regrid_one:
        i, tr = live[0]
        which = np.where(np.isnan(tr.lo), -1, i).astype(np.int32)
        return Band(tr.t_s, tr.y, tr.lo, tr.hi, len(traces), which, which.copy())
    cells = len(edges) - 1
    if cells < 1 or not live:
        empty = np.zeros(0)
        none = np.zeros(0, dtype=np.int32)
        return Band(empty, empty, empty, empty, len(traces), none, none)
    centres = (edges[:-1] + edges[1:]) / 2
    mids = np.full((len(live), cells), np.nan)
    los = np.full((len(live), cells), np.nan)
    his = np.full((len(live), cells), np.nan)
    for k, (_, tr) in enumerate(live):
        inside = (centres >= tr.t_s[0]) & (centres <= tr.t_s[-1])
        mids[k, inside] = np.interp(centres[inside], tr.t_s, tr.y)
        lo = np.where(inside, np.interp(centres, tr.t_s, tr.lo), np.nan)
        hi = np.where(inside, np.interp(centres, tr.t_s, tr.hi), np.nan)
        cell = np.clip(np.searchsorted(edges, tr.t_s, side="right") - 1, 0, cells - 1)
        ok = ~np.isnan(tr.lo)
        lo = np.where(np.isnan(lo), np.inf, lo)
        hi = np.where(np.isnan(hi), -np.inf, hi)
        np.minimum.at(lo, cell[ok], tr.lo[ok])
        np.maximum.at(hi, cell[ok], tr.hi[ok])
        los[k] = np.where(np.isfinite(lo), lo, np.nan)
        his[k] = np.where(np.isfinite(hi), hi, np.nan)
    index = np.asarray([i for i, _ in live], dtype=np.int32)
    lo_k, hi_k = _which(los, "min"), _which(his, "max")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN cells: gaps
        mid = np.nanmedian(mids, axis=0)
        lo_all = np.nanmin(los, axis=0)
        hi_all = np.nanmax(his, axis=0)
    return Band(centres, mid, lo_all, hi_all, len(traces), np.where(lo_k >= 0, index[lo_k], -1).astype(np.int32),
                np.where(hi_k >= 0, index[hi_k], -1).astype(np.int32))
