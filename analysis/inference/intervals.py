"""t-intervals of a mean and of a difference between two variants' runs.

Each interval is ``estimate +/- t(df, (1 + confidence) / 2) * se``:

- a mean of ``n`` runs: ``se = sd / sqrt(n)``, ``df = n - 1`` (:func:`mean_t`);
- paired, when both variants were flown on the same seed values (the simulator draws the same
  noise for every variant at one seed: common random numbers): the per-seed differences
  ``a_k - b_k`` as one sample (:func:`paired_t`);
- otherwise unpaired with unequal variances (Welch): ``se = sqrt(sd_a^2/n_a + sd_b^2/n_b)``,
  ``df`` by Welch-Satterthwaite (:func:`welch_t`).

The array functions are vectorized along ``axis`` (the calibration battery draws thousands of
campaigns at once); :func:`mean_interval`, :func:`difference_interval` and :func:`compare` give
one :class:`Interval` for one set of runs. A side with zero spread gives a zero-width interval.
"""
from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from analysis.errors import CheckinError

#: The confidence of an interval nobody asked a level for (a headline number's spread).
DEFAULT_CONFIDENCE = 0.95
#: Method names, as a verdict prints them.
MEAN_T = "t"
PAIRED_T = "paired t"
WELCH_T = "Welch t"


class InferenceError(CheckinError):
    """An interval asked of numbers that cannot give one (a confidence outside (0, 1), too few runs)."""


class Bounds(NamedTuple):
    """Arrays (or numbers) of estimates, interval bounds, standard errors and degrees of freedom."""

    estimate: NDArray[np.float64]
    low: NDArray[np.float64]
    high: NDArray[np.float64]
    se: NDArray[np.float64]
    df: NDArray[np.float64]


def _confidence(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise InferenceError(f"confidence must be between 0 and 1 (exclusive), got {confidence}")
    return float(confidence)


def t_quantile(df: ArrayLike, p: float) -> NDArray[np.float64]:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom (``inf``: the normal)."""
    from scipy.special import stdtrit  # scipy.special only: 0.1 s, not scipy.stats' 0.6 s

    return np.asarray(stdtrit(np.asarray(df, dtype=float), p), dtype=float)


def _bounds(estimate: NDArray[np.float64], se: NDArray[np.float64], df: NDArray[np.float64], confidence: float) -> Bounds:
    q = t_quantile(np.where(se > 0, df, np.inf), 0.5 + _confidence(confidence) / 2.0)
    half = np.where(se > 0, q * se, 0.0)
    return Bounds(estimate, estimate - half, estimate + half, se, df)


def _sample(x: ArrayLike, axis: int, what: str) -> NDArray[np.float64]:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.shape[axis] < 2:
        raise InferenceError(f"{what} needs at least 2 values along the axis, got {0 if arr.ndim == 0 else arr.shape[axis]}")
    return arr


def mean_t(x: ArrayLike, confidence: float = DEFAULT_CONFIDENCE, axis: int = -1) -> Bounds:
    """The t-interval of the mean of ``x`` along ``axis`` (at least 2 values).

    Raises:
        InferenceError: fewer than 2 values, or a confidence outside (0, 1).
    """
    arr = _sample(x, axis, "a t-interval of a mean")
    n = arr.shape[axis]
    estimate = arr.mean(axis=axis)
    se = arr.std(axis=axis, ddof=1) / math.sqrt(n)
    return _bounds(estimate, se, np.full_like(estimate, n - 1.0), confidence)


def paired_t(a: ArrayLike, b: ArrayLike, confidence: float = DEFAULT_CONFIDENCE, axis: int = -1) -> Bounds:
    """The paired t-interval of ``mean(a - b)``: ``a[k]`` and ``b[k]`` flown on the same seed.

    Raises:
        InferenceError: fewer than 2 pairs, or a confidence outside (0, 1).
    """
    return mean_t(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), confidence, axis)


def welch_t(a: ArrayLike, b: ArrayLike, confidence: float = DEFAULT_CONFIDENCE, axis: int = -1) -> Bounds:
    """Welch's t-interval of ``mean(a) - mean(b)`` (unequal variances, at least 2 values a side).

    Raises:
        InferenceError: fewer than 2 values on a side, or a confidence outside (0, 1).
    """
    xa, xb = _sample(a, axis, "Welch's interval"), _sample(b, axis, "Welch's interval")
    na, nb = xa.shape[axis], xb.shape[axis]
    va = xa.var(axis=axis, ddof=1) / na
    vb = xb.var(axis=axis, ddof=1) / nb
    total = va + vb
    with np.errstate(invalid="ignore", divide="ignore"):
        df = np.where(total > 0, total ** 2 / (va ** 2 / (na - 1) + vb ** 2 / (nb - 1)), np.inf)
    return _bounds(xa.mean(axis=axis) - xb.mean(axis=axis), np.sqrt(total), df, confidence)


@dataclass(frozen=True)
class Interval:
    """One interval: the estimate, its bounds, how it was made and what it rests on.

    ``n``: the values per side (paired: the pairs, twice; a mean: one side). ``sd``: the
    spread it was made from (paired: of the differences; Welch: of each side; a mean: of the
    values), which :func:`analysis.inference.power.runs_needed` scales.
    """

    estimate: float
    low: float
    high: float
    confidence: float
    method: str
    n: tuple[int, ...]
    sd: tuple[float, ...]
    se: float
    df: float

    @property
    def paired(self) -> bool:
        return self.method == PAIRED_T

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2.0


def _finite(values: Sequence[float] | ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float).ravel()
    if not np.isfinite(arr).all():
        raise InferenceError("an interval needs finite values")
    return arr


def _interval(b: Bounds, confidence: float, method: str, n: tuple[int, ...], sd: tuple[float, ...]) -> Interval:
    return Interval(float(b.estimate), float(b.low), float(b.high), confidence, method, n, sd, float(b.se), float(b.df))


def mean_interval(values: Sequence[float] | ArrayLike, confidence: float = DEFAULT_CONFIDENCE) -> Interval | None:
    """The t-interval of the mean of ``values``; None below two values (the spread is unknown)."""
    x = _finite(values)
    if x.size < 2:
        return None
    return _interval(mean_t(x, confidence), confidence, MEAN_T, (x.size,), (float(x.std(ddof=1)),))


def difference_interval(a: Sequence[float] | ArrayLike, b: Sequence[float] | ArrayLike,
                        confidence: float = DEFAULT_CONFIDENCE, *, paired: bool) -> Interval | None:
    """The interval of ``mean(a) - mean(b)``: paired (``a[k]``, ``b[k]`` one seed) or Welch.
    None when a side (or the pairs) has fewer than two values.

    Raises:
        InferenceError: paired sides of different lengths, a value that is not finite.
    """
    xa, xb = _finite(a), _finite(b)
    if paired:
        if xa.size != xb.size:
            raise InferenceError(f"paired sides differ in length ({xa.size} and {xb.size})")
        if xa.size < 2:
            return None
        d = xa - xb
        return _interval(paired_t(xa, xb, confidence), confidence, PAIRED_T, (xa.size, xb.size), (float(d.std(ddof=1)),))
    if xa.size < 2 or xb.size < 2:
        return None
    return _interval(welch_t(xa, xb, confidence), confidence, WELCH_T, (xa.size, xb.size),
                     (float(xa.std(ddof=1)), float(xb.std(ddof=1))))


@dataclass(frozen=True)
class Pairing:
    """How two sides' runs pair up: ``pairs`` (index into a, index into b) when both were flown
    on the same seed values, else None; ``reason`` says which, in words."""

    pairs: tuple[tuple[int, int], ...] | None
    reason: str


def _seed_key(seed: Hashable | None) -> str | None:
    return None if seed is None else str(seed)


def seed_pairs(seeds_a: Sequence[Hashable | None], seeds_b: Sequence[Hashable | None]) -> Pairing:
    """Pair two sides' runs by seed value: only when every run has a seed, no seed repeats
    within a side, and both sides hold the same seed values (``0`` and ``"0"`` are one seed).
    Otherwise unpaired, with the reason."""
    ka, kb = [_seed_key(s) for s in seeds_a], [_seed_key(s) for s in seeds_b]
    if not ka or not kb:
        return Pairing(None, "a side has no runs")
    if None in ka or None in kb:
        return Pairing(None, "unpaired: a run has no seed value")
    for side in (ka, kb):
        repeated = sorted({k for k in side if k is not None and side.count(k) > 1})
        if repeated:
            return Pairing(None, f"unpaired: seed {repeated[0]} is flown twice by one variant")
    if set(ka) != set(kb):
        shared = len(set(ka) & set(kb))
        return Pairing(None, f"unpaired: the variants were flown on different seeds ({shared} shared; "
                             f"{len(ka)} and {len(kb)} runs)")
    where_b = {k: j for j, k in enumerate(kb)}
    return Pairing(tuple((i, where_b[k]) for i, k in enumerate(ka)), f"paired by seed ({len(ka)} seeds)")


def compare(a: Sequence[float], b: Sequence[float], seeds_a: Sequence[Any], seeds_b: Sequence[Any],
            confidence: float = DEFAULT_CONFIDENCE) -> tuple[Interval | None, Pairing]:
    """The interval of ``mean(a) - mean(b)``, paired by seed when :func:`seed_pairs` pairs the
    two sides (``seeds_a[i]`` is the seed of ``a[i]``), else Welch; and the pairing.

    Raises:
        InferenceError: a value that is not finite, or ``seeds`` not as long as their values.
    """
    if len(seeds_a) != len(a) or len(seeds_b) != len(b):
        raise InferenceError("every value needs its seed")
    pairing = seed_pairs(seeds_a, seeds_b)
    if pairing.pairs is not None:
        xa = [a[i] for i, _ in pairing.pairs]
        xb = [b[j] for _, j in pairing.pairs]
        return difference_interval(xa, xb, confidence, paired=True), pairing
    return difference_interval(a, b, confidence, paired=False), pairing
