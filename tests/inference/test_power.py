"""The probability an interval decides, against scipy.stats.nct and a Monte Carlo of the
intervals themselves; the runs-needed estimate is the fewest runs that reach the power."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis.inference import decision_power, paired_t, runs_needed, welch_t


def _nct_power(effect: float, margin: float, sd: float, n: int, confidence: float = 0.95) -> float:
    df = n - 1
    return float(stats.nct.sf(stats.t.ppf(0.5 + confidence / 2, df), df, abs(effect - margin) * math.sqrt(n) / sd))


@pytest.mark.parametrize("n", [2, 3, 5, 10, 40])
def test_paired_power_is_the_noncentral_t(n: int) -> None:
    for effect in (0.0, 0.5, 1.5, 3.0):
        assert float(decision_power(effect, 1.0, (0.8,), n, paired=True)) == pytest.approx(
            _nct_power(effect, 1.0, 0.8, n), abs=1e-9)


def test_power_matches_a_monte_carlo_of_the_intervals() -> None:
    rng = np.random.default_rng(11)
    reps = 40_000
    for n, paired in ((3, True), (5, True), (10, True), (5, False), (10, False)):
        a = rng.normal(2.0, 0.5, (reps, n))  # paired: the differences themselves
        b = np.zeros((reps, n)) if paired else rng.normal(0.0, 0.5, (reps, n))
        bounds = paired_t(a, b) if paired else welch_t(a, b)
        simulated = float(np.mean(bounds.low > 1.0))
        analytic = float(decision_power(2.0, 1.0, (0.5,) if paired else (0.5, 0.5), n, paired=paired))
        # paired: exact (the noncentral t); Welch: its df is estimated, so the plug-in power is an
        # approximation, measured 2.4 points high at 5 runs per side
        slack = 0.005 if paired else 0.035
        assert simulated == pytest.approx(analytic, abs=4 * math.sqrt(analytic * (1 - analytic) / reps) + slack), (n, paired)


def test_runs_needed_is_the_fewest_runs_reaching_the_power() -> None:
    for effect, margin, sd in ((2.0, 1.0, 1.0), (1.3, 1.0, 0.4), (0.4, 1.0, 0.9), (1.05, 1.0, 0.2)):
        n = runs_needed(effect, margin, (sd,), paired=True)
        assert n is not None and _nct_power(effect, margin, sd, n) >= 0.8
        if n > 2:
            assert _nct_power(effect, margin, sd, n - 1) < 0.8
    assert runs_needed(2.0, 1.0, (1.0,), paired=True) == 10
    assert runs_needed(2.0, 1.0, (1.0,), paired=True, at_least=12) == 12
    assert runs_needed(1.0, 1.0, (1.0,), paired=True) is None  # at the margin: nothing decides
    assert runs_needed(0.5, 1.0, (0.0,), paired=True, at_least=3) == 3  # no spread: decided at once


def test_unpaired_runs_needed_uses_both_sides_spread() -> None:
    n = runs_needed(1.5, 1.0, (0.6, 0.8), paired=False, at_least=3)
    assert n is not None
    assert float(decision_power(1.5, 1.0, (0.6, 0.8), n, paired=False)) >= 0.8
    assert float(decision_power(1.5, 1.0, (0.6, 0.8), n - 1, paired=False)) < 0.8
    # a Monte Carlo of n runs per side at that spread decides about that often
    rng = np.random.default_rng(5)
    a, b = rng.normal(1.5, 0.6, (20_000, n)), rng.normal(0.0, 0.8, (20_000, n))
    assert float(np.mean(welch_t(a, b).low > 1.0)) == pytest.approx(0.8, abs=0.03)
