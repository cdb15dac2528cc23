"""How likely an interval decides, and how many runs per side a decision would need.

An interval of a difference *decides* against a margin ``m`` (a claim's minimum effect) when
it lies wholly on one side of it: its low bound above ``m`` (the improvement is there) or its
high bound below (it is not). With ``n`` runs per side, true difference ``effect`` and spread
``sd``, the statistic ``(estimate - m) / se`` follows a noncentral t with ``df`` degrees of
freedom and noncentrality ``|effect - m| / se``, so the probability of deciding is
``1 - nctdtr(df, nc, t(df, (1 + confidence) / 2))``: exact for normal paired differences,
Welch's approximation unpaired (the battery in tests/inference measures both).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from analysis.inference.intervals import DEFAULT_CONFIDENCE, InferenceError, t_quantile

#: The probability of deciding that "would likely decide" means.
TARGET_POWER = 0.8
#: The most runs per side :func:`runs_needed` looks at.
MAX_RUNS = 1000


def _se_df(sd: Sequence[float], n: NDArray[np.float64], paired: bool) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if paired:
        if len(sd) != 1:
            raise InferenceError(f"a paired spread is one number (of the differences), got {len(sd)}")
        return np.asarray(sd[0] / np.sqrt(n)), n - 1.0
    if len(sd) != 2:
        raise InferenceError(f"an unpaired spread is one number per side, got {len(sd)}")
    va, vb = sd[0] ** 2 / n, sd[1] ** 2 / n
    total = va + vb
    with np.errstate(invalid="ignore", divide="ignore"):
        df = np.where(total > 0, total ** 2 / ((va ** 2 + vb ** 2) / (n - 1.0)), np.inf)
    return np.sqrt(total), df


def decision_power(effect: ArrayLike, margin: float, sd: Sequence[float], n: ArrayLike, *, paired: bool,
                   confidence: float = DEFAULT_CONFIDENCE) -> NDArray[np.float64]:
    """The probability that the interval of a difference with true value ``effect``, made
    from ``n`` runs per side (>= 2) with spread ``sd`` (paired: ``(sd of the differences,)``;
    unpaired: ``(sd_a, sd_b)``), lies wholly on ``effect``'s side of ``margin``.

    Broadcasts over ``effect`` and ``n``. ``effect == margin`` is never decided (the
    probability of either side, each at most ``(1 - confidence) / 2``, is left out).

    Raises:
        InferenceError: fewer than 2 runs, a spread of the wrong length.
    """
    from scipy.special import nctdtr

    runs = np.asarray(n, dtype=float)
    if np.any(runs < 2):
        raise InferenceError("an interval needs at least 2 runs per side")
    se, df = _se_df(sd, runs, paired)
    distance = np.abs(np.asarray(effect, dtype=float) - margin)
    q = t_quantile(np.where(se > 0, df, np.inf), 0.5 + confidence / 2.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        nc = np.where(se > 0, distance / np.where(se > 0, se, 1.0), 0.0)
        p = 1.0 - nctdtr(np.where(se > 0, df, np.inf), nc, q)
    # a zero spread decides at once, unless the estimate sits on the margin
    out = np.where(se > 0, p, np.where(distance > 0, 1.0, 0.0))
    return np.asarray(np.where(distance > 0, out, 0.0), dtype=float)


def runs_needed(effect: float, margin: float, sd: Sequence[float], *, paired: bool,
                confidence: float = DEFAULT_CONFIDENCE, power: float = TARGET_POWER, at_least: int = 2,
                at_most: int = MAX_RUNS) -> int | None:
    """The fewest runs per side (at least ``at_least``, >= 2) whose interval would decide
    against ``margin`` with probability ``power``, if the true difference and the spread
    were the ones observed (a plug-in estimate: a planning figure, not a promise).

    Returns:
        The number of runs per side, or None when even ``at_most`` would not (the observed
        difference sits at the margin).
    """
    if not all(math.isfinite(s) and s >= 0 for s in sd) or not math.isfinite(effect):
        raise InferenceError("runs_needed needs a finite effect and spread")
    lo = max(2, int(at_least))
    if float(decision_power(effect, margin, sd, lo, paired=paired, confidence=confidence)) >= power:
        return lo
    if float(decision_power(effect, margin, sd, at_most, paired=paired, confidence=confidence)) < power:
        return None
    hi = at_most  # power rises with n: bisect between a failing lo and a passing hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if float(decision_power(effect, margin, sd, mid, paired=paired, confidence=confidence)) >= power:
            hi = mid
        else:
            lo = mid
    return hi
