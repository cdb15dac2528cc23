"""Inference over plain arrays: the intervals a verdict and a headline number rest on.

scipy.stats-style functions of numbers only (no check-in, no claim, no file):

- :mod:`.intervals`: the t-interval of a mean, and of a difference of two variants' runs:
  paired by seed (:func:`seed_pairs`) when both were flown on the same seed values, else
  Welch's unequal-variance t. Both are vectorized along an axis for the calibration battery.
- :mod:`.power`: the probability that such an interval lies wholly on one side of a margin
  (noncentral t), and the runs per side a decision would likely need.

Why t-intervals: their coverage holds at 3 to 10 runs (exact for normal paired differences,
within two points of nominal for Welch; measured in tests/inference and
bench/bench_calibration.py), where a percentile bootstrap is too narrow and an exact
sign-flip test cannot reach 95 % below six pairs.
"""
from __future__ import annotations

from analysis.inference.intervals import (
    DEFAULT_CONFIDENCE,
    MEAN_T,
    PAIRED_T,
    WELCH_T,
    Bounds,
    InferenceError,
    Interval,
    Pairing,
    compare,
    difference_interval,
    mean_interval,
    mean_t,
    paired_t,
    seed_pairs,
    t_quantile,
    welch_t,
)
from analysis.inference.power import decision_power, runs_needed

__all__ = ["DEFAULT_CONFIDENCE", "MEAN_T", "PAIRED_T", "WELCH_T", "Bounds", "InferenceError", "Interval", "Pairing",
           "compare", "decision_power", "difference_interval", "mean_interval", "mean_t", "paired_t", "runs_needed",
           "seed_pairs", "t_quantile", "welch_t"]
