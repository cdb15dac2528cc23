"""Steps across nights: the rule that finds where a variant's metric moved to a new level.

The series of one variant's metric is its level on each night (the mean over the night's
usable runs, :meth:`analysis.contract.folder.Checkin.mean`), oldest first. A *step* is a
change point that survives three tests (:data:`RULE` says it in one line for the report):

1. **Segmentation.** The levels are standardized by the noise ``sigma`` of one night's level
   and cut into runs of nights of constant mean by exact penalized least squares (optimal
   partitioning: minimise the within-run sum of squares plus :attr:`Rule.z` squared per
   change point; the same objective as ``ruptures``' PELT with the ``l2`` cost, which the tests
   check it against). With that penalty a cut between two long runs is kept when the
   difference of their means exceeds ``z`` standard errors.
2. **Significance.** For each cut, the difference of the mean levels of the runs on either side
   in units of its standard error ``sigma * sqrt(1/n_before + 1/n_after)`` is at least ``z``
   (4: about 6e-5 two-sided for Gaussian noise, so a year of nightly series of dozens of
   metrics raises few false alarms).
3. **Effect size.** The shift is at least :attr:`Rule.min_effect` (5 %) of the larger of the
   two levels, and at least :attr:`Rule.min_before` (3) nights of the series precede it.

A cut failing 2 or 3 is removed (the one with the smallest z first) and its two runs merged;
the tests repeat until every cut passes. The last night may be a run of its own, so a step is
found on the night it happens; a single odd night is then two steps (there and back), which
the nights after it show.

**The noise.** ``sigma`` is the largest of: the seed spread (the pooled within-night standard
deviation of the runs' values, divided by the square root of the median number of runs a
night: the noise of a night's mean), the night-to-night spread (1.4826 x the median absolute
difference of consecutive levels / sqrt 2: robust to the steps themselves), and a floor of
``min_effect x median |level| / z``, so that a perfectly repeatable metric (the same seeds
every night) still needs the minimum effect to step.

Everything here is numpy over plain arrays; the segmentation is batched over all series of
the same length (one loop over the nights), so a year of nights of every variant's summary
metrics takes milliseconds.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Rule:
    """The parameters of the step rule (see the module docstring)."""

    z: float = 4.0
    min_effect: float = 0.05
    min_before: int = 3

    def text(self) -> str:
        return (f"a step is a change point of a variant's nightly level (exact penalized least squares, "
                f"penalty z^2 per change point) whose shift is at least z = {self.z:g} standard errors "
                f"(noise of a night's level: the largest of the seed spread of its mean, the night-to-night spread "
                f"and {self.min_effect:.0%} of the median level / z) and at least {self.min_effect:.0%} of the larger "
                f"level, with at least {self.min_before} nights before it")


RULE = Rule()


@dataclass(frozen=True)
class Series:
    """One variant's metric over nights: the level of each night (mean of its usable runs), how
    many runs made it, and their sample variance (NaN with fewer than two runs)."""

    levels: np.ndarray
    counts: np.ndarray
    variances: np.ndarray

    def __len__(self) -> int:
        return len(self.levels)


@dataclass(frozen=True)
class Shift:
    """A step found in a series: ``index`` is the first night at the new level."""

    index: int
    before: float
    after: float
    n_before: int
    n_after: int
    noise: float
    z: float


MAD_TO_SD = 1.4826


def noise(series: Series, rule: Rule = RULE) -> float:
    """The standard deviation of one night's level the rule uses (module docstring)."""
    x = np.asarray(series.levels, dtype=float)
    k = np.asarray(series.counts, dtype=float)
    v = np.asarray(series.variances, dtype=float)
    parts = [0.0]
    several = (k >= 2) & np.isfinite(v)
    if several.any():
        dof = (k[several] - 1).sum()
        pooled = float(((k[several] - 1) * v[several]).sum() / dof)
        parts.append(math.sqrt(max(pooled, 0.0) / float(np.median(k))))
    if len(x) >= 3:
        parts.append(MAD_TO_SD * float(np.median(np.abs(np.diff(x)))) / math.sqrt(2.0))
    scale = float(np.median(np.abs(x))) if len(x) else 0.0
    parts.append(rule.min_effect * scale / rule.z)
    parts.append(1e-12 * max(1.0, float(np.max(np.abs(x))) if len(x) else 1.0))
    return max(parts)


def segment(y: np.ndarray, penalty: float) -> list[list[int]]:
    """Exact penalized least-squares segmentation of each row of ``y`` (S, n).

    Minimises, per row, the sum over runs of the squared deviations from the run's mean plus
    ``penalty`` per change point (optimal partitioning; runs of any length >= 1).

    Returns:
        Per row, the change points: indices ``i`` where a new run starts (0 < i < n), ascending.
    """
    y = np.atleast_2d(np.asarray(y, dtype=float))
    rows, n = y.shape
    if n == 0:
        return [[] for _ in range(rows)]
    p1 = np.concatenate([np.zeros((rows, 1)), np.cumsum(y, axis=1)], axis=1)
    p2 = np.concatenate([np.zeros((rows, 1)), np.cumsum(y * y, axis=1)], axis=1)
    best = np.empty((rows, n + 1))
    best[:, 0] = -penalty
    last = np.zeros((rows, n + 1), dtype=np.int64)
    for t in range(1, n + 1):
        s = np.arange(t)
        length = (t - s).astype(float)
        s1 = p1[:, t:t + 1] - p1[:, :t]
        cost = (p2[:, t:t + 1] - p2[:, :t]) - s1 * s1 / length
        total = best[:, :t] + np.maximum(cost, 0.0) + penalty
        arg = np.argmin(total, axis=1)
        last[:, t] = arg
        best[:, t] = total[np.arange(rows), arg]
    out = []
    for r in range(rows):
        cps, t = [], n
        while t > 0:
            t = int(last[r, t])
            if t > 0:
                cps.append(t)
        out.append(sorted(cps))
    return out


def _test(x: np.ndarray, bounds: list[int], i: int, sigma: float, rule: Rule) -> tuple[bool, Shift]:
    """Cut ``bounds[i + 1]`` between runs ``bounds[i]:bounds[i+1]`` and ``bounds[i+1]:bounds[i+2]``."""
    a, c, b = bounds[i], bounds[i + 1], bounds[i + 2]
    before, after = float(np.mean(x[a:c])), float(np.mean(x[c:b]))
    n_a, n_b = c - a, b - c
    se = sigma * math.sqrt(1.0 / n_a + 1.0 / n_b)
    z = abs(after - before) / se if se > 0 else math.inf
    big = abs(after - before) >= rule.min_effect * max(abs(before), abs(after))
    ok = c >= rule.min_before and big and z >= rule.z and after != before
    return ok, Shift(index=c, before=before, after=after, n_before=n_a, n_after=n_b, noise=sigma, z=z)


def qualify(x: np.ndarray, cuts: Sequence[int], sigma: float, rule: Rule = RULE) -> list[Shift]:
    """The cuts that pass significance and effect size, after merging those that do not."""
    x = np.asarray(x, dtype=float)
    cuts = sorted(cuts)
    while True:
        bounds = [0, *cuts, len(x)]
        tested = [_test(x, bounds, i, sigma, rule) for i in range(len(cuts))]
        failing = [(shift.z, i) for i, (ok, shift) in enumerate(tested) if not ok]
        if not failing:
            return [shift for _, shift in tested]
        _, worst = min(failing)
        del cuts[worst]


def find_steps(series: Sequence[Series], rule: Rule = RULE) -> list[list[Shift]]:
    """The steps of each series (oldest night first); batched over series of equal length.

    Args:
        series: the series; NaN levels are not allowed (leave the night out of the series).
        rule: the thresholds.

    Returns:
        For each series, its steps in night order.
    """
    out: list[list[Shift]] = [[] for _ in series]
    sigmas = [noise(s, rule) for s in series]
    by_length: dict[int, list[int]] = {}
    for i, s in enumerate(series):
        if len(s) >= rule.min_before + 1:
            by_length.setdefault(len(s), []).append(i)
    for idx in by_length.values():
        y = np.stack([np.asarray(series[i].levels, dtype=float) / sigmas[i] for i in idx])
        for i, cuts in zip(idx, segment(y, rule.z ** 2), strict=True):
            out[i] = qualify(series[i].levels, cuts, sigmas[i], rule)
    return out
