"""The calibration battery: simulated campaigns through the inference and the decision rule.

Shared by tests/inference/test_calibration.py (bounded counts) and bench/bench_calibration.py
(the figures in docs/calibration.md and BENCHMARKS.md). Nothing here re-implements the rule:
intervals come from :mod:`analysis.inference` (vectorized), verdicts on improvements from
:func:`analysis.adjudication.judge_improvement`, one simulated claim at a time.

The noise model is the demo's (measured on 5 seeds of the demo campaign, docs/calibration.md):
a run's metric is ``level * (1 + common_k + own_k)`` where ``common_k`` is what seed ``k`` does
to every variant flown on it (common random numbers) and ``own_k`` what it does to this one
variant alone. Paired by seed, ``common`` cancels; unpaired (different seeds), it does not.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from analysis.adjudication import judge_improvement
from analysis.inference import paired_t, welch_t

#: the battery's incumbent level and minimum effect: 5 % (the template default) of 1.0
LEVEL = 1.0
MIN_EFFECT = 0.05
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Noise:
    """Per-seed relative noise: ``own`` (sd of the part a variant draws alone: paired
    differences have sd ``own * sqrt(2)``) and ``common`` (sd of the part every variant flown
    on the seed shares)."""

    own: float
    common: float

    @property
    def paired_sd(self) -> float:
        """The sd of a paired difference, relative to the level."""
        return float(self.own * np.sqrt(2.0))


#: the reference noise: paired differences with sd half the minimum effect (0.025; the demo's
#: claimed metrics span 0.002-0.062 of their level), seeds moving every variant 4x as much
REFERENCE = Noise(own=0.5 * MIN_EFFECT / np.sqrt(2.0), common=4 * 0.5 * MIN_EFFECT)

Draw = Callable[[np.random.Generator, tuple[int, ...]], np.ndarray]


def normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal(shape)


def skewed(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """A right-skewed noise with mean 0 and sd 1 (a centred lognormal, sigma 0.5: skewness 1.75)."""
    s = 0.5
    x = rng.lognormal(0.0, s, shape)
    return (x - np.exp(s * s / 2)) / np.sqrt((np.exp(s * s) - 1) * np.exp(s * s))


def campaigns(rng: np.random.Generator, reps: int, n: int, effect: float, noise: Noise, *, paired: bool,
              draw: Draw = normal, n_inc: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``reps`` simulated campaigns of ``n`` candidate and ``n_inc`` (default ``n``) incumbent
    runs, the candidate better by ``effect`` (relative, lower is better: its level is
    ``LEVEL * (1 - effect)``). Paired: both flown on the same seeds (shared ``common``)."""
    m = n if n_inc is None else n_inc
    common_c = draw(rng, (reps, n)) * noise.common
    common_i = common_c[:, :m] if paired else draw(rng, (reps, m)) * noise.common
    cand = LEVEL * (1 - effect) * (1 + common_c + draw(rng, (reps, n)) * noise.own)
    inc = LEVEL * (1 + common_i + draw(rng, (reps, m)) * noise.own)
    return cand, inc


def coverage(rng: np.random.Generator, reps: int, n: int, *, paired: bool, noise: Noise = REFERENCE,
             draw: Draw = normal, n_inc: int | None = None, own_ratio: float = 1.0) -> float:
    """How often the interval of ``mean(inc) - mean(cand)`` holds the true difference.
    ``own_ratio`` scales the candidate's own noise (unequal variances, unpaired)."""
    if paired and own_ratio != 1.0:
        raise ValueError("own_ratio is for unpaired campaigns")
    effect = 2 * MIN_EFFECT
    cand, inc = campaigns(rng, reps, n, effect, Noise(noise.own * own_ratio, noise.common), paired=paired, draw=draw,
                          n_inc=n_inc)
    truth = LEVEL * effect
    b = paired_t(inc, cand, CONFIDENCE) if paired else welch_t(inc, cand, CONFIDENCE)
    return float(np.mean((b.low <= truth) & (truth <= b.high)))


def accept_rate(rng: np.random.Generator, claims: int, n: int, effect: float, *, paired: bool, noise: Noise = REFERENCE,
                min_runs: int = 3, draw: Draw = normal) -> float:
    """The fraction of ``claims`` simulated claims "the candidate improves the metric (lower is
    better) by at least 5 %" whose improvement the rule counts (status ``improved``), with a
    true improvement of ``effect`` (relative to the level)."""
    cand, inc = campaigns(rng, claims, n, effect, noise, paired=paired, draw=draw)
    seeds_c = list(range(n))
    seeds_i = seeds_c if paired else list(range(1000, 1000 + n))
    accepted = 0
    for c, i in zip(cand, inc, strict=True):
        call = judge_improvement(c.tolist(), i.tolist(), seeds_c, seeds_i, sign=-1.0,
                                 threshold=MIN_EFFECT * abs(float(np.mean(i))), confidence=CONFIDENCE, min_runs=min_runs)
        accepted += call.status == "improved"
    return accepted / claims
