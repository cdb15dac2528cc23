"""The step rule on sequences whose answer is worked out by hand, and its segmentation against
ruptures' PELT (the same objective, solved by another implementation)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.history.detect import RULE, Series, find_steps, noise, segment


def _series(levels, counts=2, variances=0.0) -> Series:
    x = np.asarray(levels, dtype=float)
    return Series(x, np.full(len(x), counts), np.full(len(x), float(variances)))


def test_a_clean_step_names_its_night_levels_and_z() -> None:
    s = _series([1, 1, 1, 1, 1, 2, 2, 2], counts=2, variances=0.01)
    # noise: seed spread sqrt(0.01 / 2) = 0.070711 beats the night-to-night spread (median |diff| = 0) and
    # the floor 0.05 * median|x| (1) / 4 = 0.0125
    assert noise(s) == pytest.approx(math.sqrt(0.005))
    (step,) = find_steps([s])[0]
    assert (step.index, step.before, step.after, step.n_before, step.n_after) == (5, 1.0, 2.0, 5, 3)
    assert step.z == pytest.approx(1.0 / (math.sqrt(0.005) * math.sqrt(1 / 5 + 1 / 3)))


def test_a_step_on_the_last_night_is_found_that_night() -> None:
    (step,) = find_steps([_series([1.0] * 6 + [1.5], variances=1e-4)])[0]
    assert (step.index, step.n_before, step.n_after, step.after) == (6, 6, 1, 1.5)


def test_shifts_below_the_minimum_effect_are_not_steps() -> None:
    # 3 % of the larger level with no noise at all: the floor noise 0.05 * 1 / 4 makes z = 0.03 / (0.0125 * 0.73) ~ 3.3
    assert find_steps([_series([1.0] * 5 + [1.03] * 5)]) == [[]]
    # and 6 % passes both gates
    (step,) = find_steps([_series([1.0] * 5 + [1.06] * 5)])[0]
    assert step.index == 5 and step.after == pytest.approx(1.06)


def test_a_shift_within_the_seed_noise_is_not_a_step() -> None:
    # 20 % shift, but a seed spread of 0.5 (sd) with 2 runs: sigma = 0.354, z = 0.2 / (0.354 * 0.63) = 0.9
    assert find_steps([_series([1.0] * 5 + [1.2] * 5, variances=0.25)]) == [[]]


def test_a_step_needs_three_nights_before_it() -> None:
    assert find_steps([_series([1, 1, 2, 2, 2, 2])]) == [[]]
    (step,) = find_steps([_series([1, 1, 1, 2, 2, 2])])[0]
    assert step.index == 3


def test_from_exactly_zero_is_a_step() -> None:
    (step,) = find_steps([_series([0, 0, 0, 0, 0.02, 0.03, 0.025], variances=0.0)])[0]
    assert (step.index, step.before, step.after) == (4, 0.0, pytest.approx(0.025))


def test_an_odd_night_is_a_step_there_and_back() -> None:
    steps = find_steps([_series([1, 1, 1, 1, 3, 1, 1, 1], variances=1e-4)])[0]
    assert [(s.index, s.before, s.after) for s in steps] == [(4, 1.0, 3.0), (5, 3.0, 1.0)]


def test_two_steps_and_a_constant_series() -> None:
    levels = [5.0] * 6 + [7.0] * 6 + [4.0] * 6
    steps, flat = find_steps([_series(levels, variances=0.04), _series([3.0] * 18, variances=0.04)])
    assert [(s.index, s.before, s.after) for s in steps] == [(6, 5.0, 7.0), (12, 7.0, 4.0)]
    assert flat == []


def test_no_false_steps_in_pure_noise() -> None:
    """500 series of 40 nights, each night the mean of 3 runs with sd 0.1 around 1 (noise of a
    night's mean 0.058, so 5 % of the level is under one sigma): not one step."""
    rng = np.random.default_rng(14)
    series = []
    for _ in range(500):
        runs = rng.normal(1.0, 0.1, size=(40, 3))
        series.append(Series(runs.mean(axis=1), np.full(40, 3), runs.var(axis=1, ddof=1)))
    assert sum(len(s) for s in find_steps(series)) == 0


def test_the_noise_takes_the_largest_of_its_parts() -> None:
    # night-to-night: consecutive differences |0.1| everywhere -> 1.4826 * 0.1 / sqrt 2
    alternating = _series([1.0, 1.1] * 5, counts=1, variances=np.nan)
    assert noise(alternating) == pytest.approx(1.4826 * 0.1 / math.sqrt(2))
    # floor: a perfectly repeatable level of 8 -> 0.05 * 8 / 4
    assert noise(_series([8.0] * 6)) == pytest.approx(RULE.min_effect * 8 / RULE.z)


def test_segmentation_equals_ruptures_pelt() -> None:
    rpt = pytest.importorskip("ruptures")
    rng = np.random.default_rng(7)
    for _ in range(150):
        n = int(rng.integers(4, 50))
        y = rng.normal(size=n)
        for _ in range(int(rng.integers(0, 3))):
            y[int(rng.integers(1, n)):] += rng.normal(0.0, 5.0)
        pen = float(rng.uniform(1.0, 25.0))
        theirs = rpt.Pelt(model="l2", min_size=1, jump=1).fit(y).predict(pen=pen)[:-1]
        assert segment(y[None, :], pen)[0] == list(theirs), (y.tolist(), pen)


def test_series_of_different_lengths_are_batched_apart() -> None:
    a = _series([1.0] * 4 + [2.0] * 4, variances=1e-4)
    b = _series([1.0] * 10 + [3.0] * 2, variances=1e-4)
    short = _series([1.0, 5.0])
    res = find_steps([a, b, short])
    assert [s.index for s in res[0]] == [4] and [s.index for s in res[1]] == [10] and res[2] == []
