"""Envelope thinning (per run) and the per-variant band, against plain loops."""
from __future__ import annotations

import numpy as np
import pytest

from analysis.plots.envelope import BUCKETS, RAW_MAX, Envelope, aggregate, envelope, grid


def _loop_envelope(t: np.ndarray, y: np.ndarray, buckets: int) -> tuple[list[float], ...]:
    """The plain loop over equal time buckets: the reference the vectorized version must match."""
    which = [min(int((x - t[0]) * (buckets / (t[-1] - t[0]))), buckets - 1) for x in t]  # equal time buckets
    out: tuple[list[float], ...] = ([], [], [], [])
    for b in range(buckets):
        inside = np.asarray(which) == b
        if not inside.any():
            continue
        seg = y[inside]
        seg = seg[np.isfinite(seg)]
        out[0].append(float(t[inside].mean()))
        out[1].append(float(seg.mean()) if seg.size else np.nan)
        out[2].append(float(seg.min()) if seg.size else np.nan)
        out[3].append(float(seg.max()) if seg.size else np.nan)
    return out


@pytest.mark.parametrize("n", [RAW_MAX + 1, 12_000, 48_000])
def test_matches_the_loop_on_a_noisy_trace_with_holes_and_gaps(n: int) -> None:
    rng = np.random.default_rng(n)
    t = np.arange(n) * 0.002
    t[n // 2:] += 3.0  # a gap in the log: buckets without a sample
    y = np.cumsum(rng.normal(size=n))
    y[rng.integers(0, n, n // 50)] = np.nan
    y[rng.integers(0, n, 5)] = np.inf
    y[100:400] = np.nan  # buckets without a finite value
    env = envelope(t, y)
    want = _loop_envelope(t, y, BUCKETS)
    for got, ref in zip((env.t_s, env.y, env.lo, env.hi), want, strict=True):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    assert len(env.t_s) < BUCKETS  # the gap's buckets are not drawn


def test_short_traces_are_drawn_as_they_are_and_a_dip_survives_thinning() -> None:
    t = np.arange(RAW_MAX, dtype=float)
    env = envelope(t, np.sin(t))
    assert not env.thinned and np.array_equal(env.t_s, t)
    t = np.arange(500_000, dtype=float) * 0.002  # 500 Hz for 1000 s
    y = 0.1 + 0.01 * np.sin(t)
    y[271_828] = 1e-7  # a one-sample collapse
    env = envelope(t, y)
    assert env.thinned and len(env.t_s) == BUCKETS
    assert env.lo.min() == pytest.approx(1e-7)
    assert env.y.min() > 0.05  # the line through the band is the bucket's mean, the band holds the dip


def test_a_variants_seeds_become_one_median_line_in_the_band_of_every_run() -> None:
    rng = np.random.default_rng(3)
    t = np.linspace(0, 60, 3000)
    runs = [np.sin(t) + rng.normal(0, 0.1, t.size) for _ in range(5)]
    traces = [envelope(t, y) for y in runs]
    edges = grid(traces, 600)
    band = aggregate(traces, edges)
    assert band.runs == 5 and len(band.t_s) == 600
    centres = (edges[:-1] + edges[1:]) / 2
    stacked = np.vstack([np.interp(centres, t, y) for y in runs])
    np.testing.assert_allclose(band.mid, np.median(stacked, axis=0), rtol=1e-12)
    cell = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, 599)
    for c in (0, 123, 599):  # the band reaches every run's extreme sample in the cell
        inside = np.vstack(runs)[:, cell == c]
        assert band.lo[c] <= inside.min() + 1e-12 and band.hi[c] >= inside.max() - 1e-12
    assert np.all(band.lo <= band.mid) and np.all(band.mid <= band.hi)
    one = aggregate(traces[:1], edges)  # one run: its own envelope, untouched
    assert np.array_equal(one.mid, traces[0].y) and np.array_equal(one.t_s, t)


def test_runs_of_different_lengths_share_the_grid_and_leave_gaps_outside_their_span() -> None:
    a = Envelope(*(np.linspace(0, 10, 50),) * 1, np.ones(50), np.ones(50), np.ones(50))
    b = Envelope(np.linspace(0, 20, 80), np.full(80, 3.0), np.full(80, 2.0), np.full(80, 4.0))
    edges = grid([a, b], 100)
    assert edges[0] == 0 and edges[-1] == 20
    band = aggregate([a, b], edges)
    late = band.t_s > 10.5
    assert np.all(band.mid[late] == 3.0) and np.all(band.lo[late] == 2.0)  # only b is there
    early = band.t_s < 9.5
    assert np.all(band.mid[early] == 2.0) and np.all(band.lo[early] == 1.0) and np.all(band.hi[early] == 4.0)
