"""Calibration, measured: interval coverage at 3, 5 and 10 runs (paired and unpaired), the
false-accept rate of A/A comparisons and negligible changes, and the power at twice the minimum
effect at the default five seeds. Simulated campaigns (calibration_battery.py) through the
inference and the decision rule themselves; the bench (bench/bench_calibration.py) runs ten
times the counts and draws the power curve in docs/calibration.md.

Counts are bounded: 20,000 campaigns per coverage cell (standard error 0.15 points) and 1,000
claims per acceptance cell (at most 1.6 points); the heavy test has ten times as many."""
from __future__ import annotations

import math

import numpy as np
import pytest
from calibration_battery import MIN_EFFECT, REFERENCE, Noise, accept_rate, coverage, skewed

from analysis.inference import decision_power

NOMINAL = 0.95
POINTS = 0.02  # "within 2 points of nominal"


@pytest.mark.parametrize("n", [3, 5, 10])
@pytest.mark.parametrize("case", ["paired", "unpaired", "unpaired, unequal variances", "unpaired, unequal runs"])
def test_coverage_within_two_points_of_nominal(n: int, case: str) -> None:
    rng = np.random.default_rng([n, len(case)])
    kw: dict = {"paired": case == "paired"}
    if case == "unpaired, unequal variances":
        kw["own_ratio"] = 3.0
    if case == "unpaired, unequal runs":
        kw["n_inc"] = 2 * n
    got = coverage(rng, 20_000, n, **kw)
    assert abs(got - NOMINAL) <= POINTS, f"{case}, n = {n}: coverage {got:.4f}"


@pytest.mark.parametrize("paired", [True, False])
@pytest.mark.parametrize("kind,effect", [("A/A", 0.0), ("half the minimum effect", 0.5 * MIN_EFFECT),
                                         ("just below the minimum effect", 0.99 * MIN_EFFECT)])
def test_aa_and_negligible_changes_are_accepted_at_most_5_percent(kind: str, effect: float, paired: bool) -> None:
    rng = np.random.default_rng([int(effect * 1e4), paired])
    rate = accept_rate(rng, 1000, 5, effect, paired=paired)
    assert rate <= 0.05, f"{kind}, {'paired' if paired else 'unpaired'}: {rate:.1%} accepted"


def test_a_true_improvement_of_twice_the_minimum_effect_is_accepted_80_percent_at_five_seeds() -> None:
    """Five seeds per side, flown on the same seeds (the demo's default), at the reference
    noise (paired differences with sd half the minimum effect)."""
    rng = np.random.default_rng(2)
    rate = accept_rate(rng, 1000, 5, 2 * MIN_EFFECT, paired=True)
    assert rate >= 0.80, f"power {rate:.1%}"
    # and it is the noncentral t the runs-needed estimate rests on (the threshold is 5 % of the
    # incumbent's *estimated* mean, a little noise the analytic figure leaves out)
    analytic = float(decision_power(2 * MIN_EFFECT, MIN_EFFECT, (REFERENCE.paired_sd,), 5, paired=True))
    assert rate == pytest.approx(analytic, abs=4 * math.sqrt(analytic * (1 - analytic) / 1000) + 0.01)


def test_one_run_each_never_accepts_and_min_runs_holds_back_two() -> None:
    rng = np.random.default_rng(4)
    assert accept_rate(rng, 200, 1, 4 * MIN_EFFECT, paired=True) == 0.0
    assert accept_rate(rng, 200, 2, 4 * MIN_EFFECT, paired=True, noise=Noise(0.001, 0.01)) == 0.0
    assert accept_rate(rng, 200, 2, 4 * MIN_EFFECT, paired=True, noise=Noise(0.001, 0.01), min_runs=2) > 0.9


@pytest.mark.heavy
def test_calibration_at_ten_times_the_counts_heavy() -> None:
    rng = np.random.default_rng(20)
    for n in (3, 5, 10):
        for paired in (True, False):
            got = coverage(rng, 200_000, n, paired=paired)
            assert abs(got - NOMINAL) <= POINTS, (n, paired, got)
            # skewed noise (lognormal, skewness 1.75): never too narrow (measured 95.3-97.1 %:
            # Welch at 3 unpaired runs errs wide)
            got = coverage(rng, 200_000, n, paired=paired, draw=skewed)
            assert got >= NOMINAL - POINTS, (n, paired, "skewed", got)
    for n in (3, 5, 10):
        for effect in (0.0, 0.5 * MIN_EFFECT, 0.99 * MIN_EFFECT):
            assert accept_rate(rng, 10_000, n, effect, paired=True) <= 0.05
            assert accept_rate(rng, 10_000, n, effect, paired=False) <= 0.05
    assert accept_rate(rng, 10_000, 5, 2 * MIN_EFFECT, paired=True) >= 0.80
