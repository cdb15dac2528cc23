"""Reducers against numpy on the raw arrays, plain-Python loops and hand-derived cases."""
from __future__ import annotations

import math
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from analysis.schema.reducers import REDUCERS, Reduced, ReducerError, durations, get_reducer, reduce

FLOORED = ("frac_below", "frac_above", "time_below_s", "time_above_s", "longest_below_s", "longest_above_s",
           "excursions_below")

#: floats with NaN and +-inf mixed in, as a logged signal may hold them
samples = hnp.arrays(
    np.float64, st.integers(1, 60),
    elements=st.one_of(st.floats(-10, 10, allow_nan=False), st.just(np.nan), st.just(np.inf), st.just(-np.inf)),
)
floors = st.floats(-5, 5, allow_nan=False)


def _params(name: str, floor: float = 0.0) -> dict:
    return {"floor": floor} if name in FLOORED else {}


def _grid(n: int, period: float = 0.01) -> np.ndarray:
    return np.arange(n) * period


@given(samples)
@settings(max_examples=60, deadline=None)
def test_statistics_over_finite_samples_match_numpy(x: np.ndarray) -> None:
    t = _grid(x.size)
    fin = x[np.isfinite(x)]
    expected = {
        "mean": np.mean, "median": np.median, "std": np.std, "min": np.min, "max": np.max,
        "rms": lambda f: math.sqrt(sum(v * v for v in f) / len(f)),
        "max_abs": lambda f: max(abs(v) for v in f),
        "p99": lambda f: np.quantile(f, 0.99), "p50": lambda f: statistics.median(f.tolist()),
        "p99.9": lambda f: np.quantile(f, 0.999), "p0": min, "p100": max,
    }
    for name, ref in expected.items():
        r = reduce(name, x, t, {}, "m")
        assert r.n == x.size and r.n_nonfinite == x.size - fin.size and r.unit == "m"
        if fin.size == 0:
            assert math.isnan(r.value), name
        else:
            assert r.value == pytest.approx(float(ref(fin)), rel=1e-9, abs=1e-12), name


@given(samples, floors)
@settings(max_examples=60, deadline=None)
def test_fractions_count_nonfinite_as_neither(x: np.ndarray, floor: float) -> None:
    t = _grid(x.size)
    below = sum(1 for v in x if math.isfinite(v) and v < floor)
    above = sum(1 for v in x if math.isfinite(v) and v > floor)
    assert reduce("frac_below", x, t, {"floor": floor}, "m").value == pytest.approx(below / x.size)
    assert reduce("frac_above", x, t, {"floor": floor}, "m").value == pytest.approx(above / x.size)
    assert reduce("count", x, t, {}, "m").value == np.isfinite(x).sum()


def _loop_durations(t: list[float]) -> list[float]:
    """The documented duration rule, written as a plain loop."""
    diffs = [b - a for a, b in zip(t[:-1], t[1:], strict=True)]
    pos = [d for d in diffs if d > 0]
    if not pos:
        return [0.0] * len(t)
    period = statistics.median(pos)
    return [d if d <= 1.5 * period else period for d in diffs] + [period]


def _loop_longest_below(x: list[float], t: list[float], floor: float) -> tuple[float, float, int]:
    """(longest stretch, total time, number of stretches) by walking the samples."""
    dur = _loop_durations(t)
    period = statistics.median([b - a for a, b in zip(t[:-1], t[1:], strict=True) if b > a] or [0.0])
    best = total = 0.0
    current = None
    count = 0
    for i, v in enumerate(x):
        below = math.isfinite(v) and v < floor
        gap = i > 0 and period > 0 and t[i] - t[i - 1] > 1.5 * period
        if below:
            total += dur[i]
            if current is None or gap:
                current = 0.0
                count += 1
            current += dur[i]
            best = max(best, current)
        else:
            current = None
    return best, total, count


times = st.lists(st.sampled_from([0.01, 0.01, 0.01, 0.02, 0.05, 0.0]), min_size=0, max_size=59)


@given(samples, floors, times)
@settings(max_examples=80, deadline=None)
def test_time_below_and_longest_stretch_match_a_plain_loop(x: np.ndarray, floor: float, steps: list[float]) -> None:
    steps = (steps + [0.01] * x.size)[: x.size - 1]
    t = np.concatenate([[0.0], np.cumsum(steps)]) if x.size > 1 else np.zeros(1)
    best, total, count = _loop_longest_below(x.tolist(), t.tolist(), floor)
    assert reduce("longest_below_s", x, t, {"floor": floor}, "m").value == pytest.approx(best, abs=1e-12)
    assert reduce("time_below_s", x, t, {"floor": floor}, "m").value == pytest.approx(total, abs=1e-12)
    assert reduce("excursions_below", x, t, {"floor": floor}, "m").value == count
    above = reduce("longest_above_s", -x, t, {"floor": -floor}, "m").value
    assert above == pytest.approx(best, abs=1e-12)  # x < f  <=>  -x > -f


def test_longest_below_hand_case_with_a_gap() -> None:
    # 100 Hz; samples 2,3,4 below; a 0.5 s hole between samples 5 and 6; 6,7 below.
    t = np.array([0.00, 0.01, 0.02, 0.03, 0.04, 0.05, 0.55, 0.56, 0.57])
    x = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    assert reduce("longest_below_s", x, t, {"floor": 0.5}, "").value == pytest.approx(0.03)
    assert reduce("time_below_s", x, t, {"floor": 0.5}, "").value == pytest.approx(0.05)
    # below on both sides of the hole: the hole breaks the stretch and counts one period only
    x2 = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    assert reduce("longest_below_s", x2, t, {"floor": 0.5}, "").value == pytest.approx(0.02)
    assert reduce("excursions_below", x2, t, {"floor": 0.5}, "").value == 2
    assert durations(t).tolist() == pytest.approx([0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])
    assert durations(np.array([3.0])).tolist() == [0.0]


def test_floor_is_strict() -> None:
    x = np.array([0.025, 0.0249, 0.03])
    t = _grid(3)
    assert reduce("frac_below", x, t, {"floor": 0.025}, "").value == pytest.approx(1 / 3)
    assert reduce("frac_above", x, t, {"floor": 0.025}, "").value == pytest.approx(1 / 3)


def test_coverage_time_and_final() -> None:
    t = np.array([0.0, 0.1, 0.2, 0.3])
    assert reduce("coverage", np.array([True, False, True, True]), t, {}, "bool") == Reduced(0.75, "1", 4, 0)
    # NaN (unaligned) does not hold but stays in the denominator and is counted
    r = reduce("coverage", np.array([1.0, np.nan, 0.0, 1.0]), t, {}, "bool")
    assert (r.value, r.n_nonfinite) == (0.5, 1)
    with pytest.raises(ReducerError, match="coverage needs a boolean signal"):
        reduce("coverage", np.array([0.5, 1.0, 0.0, 1.0]), t, {}, "")
    x = np.array([3.0, -7.0, 2.0, np.nan])
    assert reduce("final", x, t, {}, "m").value == 2.0
    assert reduce("first", x, t, {}, "m").value == 3.0
    assert reduce("t_at_min_s", x, t, {}, "m") == Reduced(0.1, "s", 4, 1)
    assert reduce("t_at_max_s", x, t, {}, "m").value == 0.0
    assert reduce("max_abs", x, t, {}, "m").value == 7.0
    # duration: every sample counts, NaN or not: 4 samples of 0.1 s
    assert reduce("duration_s", x, t, {}, "m") == Reduced(pytest.approx(0.4), "s", 4, 1)
    # integral: each finite sample times its duration (0.1 s each)
    assert reduce("integral", x, t, {}, "m").value == pytest.approx((3 - 7 + 2) * 0.1)


@pytest.mark.parametrize(("name", "unit", "expected"), [
    ("mean", "m", "m"), ("p99", "rad", "rad"), ("frac_below", "m", "1"), ("coverage", "bool", "1"),
    ("time_below_s", "m", "s"), ("longest_below_s", "1", "s"), ("count", "m", "count"),
    ("t_at_min_s", "m", "s"), ("excursions_below", "m", "count"), ("integral", "m", "m*s"), ("integral", "1", "s"),
])
def test_unit_rules(name: str, unit: str, expected: str) -> None:
    x = np.array([0.0, 1.0])
    assert reduce(name, x, _grid(2), _params(name), unit).unit == expected


def test_every_registered_reducer_runs_on_a_small_signal() -> None:
    x = np.array([1.0, 0.0, 1.0, 0.0])
    for name in REDUCERS:
        r = reduce(name, x, _grid(4), _params(name, 0.5), "m")
        assert math.isfinite(r.value) and r.n == 4, name


@pytest.mark.parametrize(("name", "q"), [("p99", 99), ("p95", 95), ("p50", 50), ("p99.9", 99.9), ("p5", 5)])
def test_percentile_names(name: str, q: float) -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=501)
    s = sorted(x.tolist())  # linear interpolation between order statistics, by hand
    rank = q / 100 * (len(s) - 1)
    lo = int(rank)
    hand = s[lo] + (rank - lo) * (s[min(lo + 1, len(s) - 1)] - s[lo])
    assert reduce(name, x, _grid(501), {}, "m").value == pytest.approx(hand, rel=1e-12)
    assert get_reducer(name).name == name


@pytest.mark.parametrize("name", ["p101", "p", "p-1", "pp99", "p99.", "P99"])
def test_bad_percentile_names(name: str) -> None:
    with pytest.raises(ReducerError, match=f"unknown reducer '{name}'"):
        get_reducer(name)


def test_unknown_reducer_suggests() -> None:
    with pytest.raises(ReducerError, match=r"unknown reducer 'medain' \(did you mean 'median'\?\)"):
        get_reducer("medain")


def test_errors_empty_2d_params() -> None:
    with pytest.raises(ReducerError, match=r"reducer 'p99': empty window \(no samples\)"):
        reduce("p99", np.array([]), np.array([]), {}, "m")
    with pytest.raises(ReducerError, match=r"takes a 1-D signal; got shape \(3, 2\)"):
        reduce("mean", np.zeros((3, 2)), _grid(3), {}, "m")
    with pytest.raises(ReducerError, match="reducer 'frac_below' needs parameter 'floor'"):
        reduce("frac_below", np.zeros(3), _grid(3), {}, "m")
    with pytest.raises(ReducerError, match=r"unknown parameter 'flor' \(did you mean 'floor'\?\)"):
        reduce("frac_below", np.zeros(3), _grid(3), {"flor": 1}, "m")
    with pytest.raises(ReducerError, match="unknown parameter 'floor'; valid: none"):
        reduce("mean", np.zeros(3), _grid(3), {"floor": 1}, "m")
    with pytest.raises(ReducerError, match="3 values but 2 times"):
        reduce("mean", np.zeros(3), _grid(2), {}, "m")
