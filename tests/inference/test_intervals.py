"""The intervals against scipy.stats (ttest_1samp, ttest_rel, Welch's ttest_ind), the pairing
rule, the vectorized forms, and the edges: zero spread, one value, a bad confidence."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from analysis.inference import (
    InferenceError,
    compare,
    difference_interval,
    mean_interval,
    mean_t,
    paired_t,
    seed_pairs,
    welch_t,
)


@pytest.mark.parametrize("n", [2, 3, 5, 10])
@pytest.mark.parametrize("confidence", [0.8, 0.95, 0.99])
def test_intervals_equal_scipy(n: int, confidence: float) -> None:
    rng = np.random.default_rng(n * 100 + int(confidence * 100))
    for _ in range(20):
        a, b = rng.normal(1.0, 0.3, n), rng.normal(0.8, rng.uniform(0.05, 1.0), n + rng.integers(0, 3))
        one = mean_interval(a, confidence)
        assert (one.low, one.high) == pytest.approx(tuple(stats.ttest_1samp(a, 0).confidence_interval(confidence)), rel=1e-10)
        w = difference_interval(a, b, confidence, paired=False)
        ref = stats.ttest_ind(a, b, equal_var=False).confidence_interval(confidence)
        assert (w.low, w.high) == pytest.approx((ref.low, ref.high), rel=1e-10) and w.method == "Welch t" and not w.paired
        assert w.df == pytest.approx(stats.ttest_ind(a, b, equal_var=False).df)
        p = difference_interval(a, b[:n], confidence, paired=True)
        ref = stats.ttest_rel(a, b[:n]).confidence_interval(confidence)
        assert (p.low, p.high) == pytest.approx((ref.low, ref.high), rel=1e-10) and p.method == "paired t" and p.paired
        assert p.n == (n, n) and p.sd == pytest.approx((np.std(a - b[:n], ddof=1),))


def test_vectorized_along_an_axis_equals_one_at_a_time() -> None:
    rng = np.random.default_rng(3)
    a, b = rng.normal(0, 1, (50, 4)), rng.normal(0.5, 2, (50, 6))
    w, p, m = welch_t(a, b, 0.9), paired_t(a, b[:, :4], 0.9), mean_t(a.T, 0.9, axis=0)
    for k in range(50):
        one = difference_interval(a[k], b[k], 0.9, paired=False)
        assert (w.low[k], w.high[k]) == pytest.approx((one.low, one.high))
        one = difference_interval(a[k], b[k, :4], 0.9, paired=True)
        assert (p.low[k], p.high[k]) == pytest.approx((one.low, one.high))
        one = mean_interval(a[k], 0.9)
        assert (m.low[k], m.high[k]) == pytest.approx((one.low, one.high))


def test_zero_spread_gives_a_zero_width_interval() -> None:
    p = difference_interval([1.0, 2.0, 3.0], [0.5, 1.5, 2.5], paired=True)  # every difference 0.5
    assert (p.low, p.estimate, p.high) == pytest.approx((0.5, 0.5, 0.5))
    w = difference_interval([1.0, 1.0, 1.0], [0.25, 0.25], paired=False)
    assert (w.low, w.high) == (0.75, 0.75)
    # one side without spread: Welch's interval is the other side's t-interval (df = n - 1)
    w = difference_interval([1.0, 1.0, 1.0], [0.1, 0.3, 0.2, 0.4], paired=False)
    ref = stats.ttest_1samp([0.1, 0.3, 0.2, 0.4], 0).confidence_interval(0.95)
    assert w.df == pytest.approx(3.0) and (w.low, w.high) == pytest.approx((1 - ref.high, 1 - ref.low))


def test_one_value_has_no_interval_and_bad_input_is_an_error() -> None:
    assert mean_interval([0.3]) is None
    assert difference_interval([0.3], [0.2, 0.4], paired=False) is None
    assert difference_interval([0.3], [0.2], paired=True) is None
    with pytest.raises(InferenceError, match="between 0 and 1"):
        mean_interval([1.0, 2.0], 1.0)
    with pytest.raises(InferenceError, match="finite"):
        mean_interval([1.0, float("nan")])
    with pytest.raises(InferenceError, match="differ in length"):
        difference_interval([1.0, 2.0], [1.0, 2.0, 3.0], paired=True)


def test_pairing_needs_the_same_seed_values_each_once() -> None:
    p = seed_pairs([3, 1, 2], ["1", "2", "3"])  # 1 and "1" are one seed, in any order
    assert p.pairs == ((0, 2), (1, 0), (2, 1)) and p.reason == "paired by seed (3 seeds)"
    assert seed_pairs([0, 1, 2], [0, 1, 5]).pairs is None
    assert "different seeds (2 shared; 3 and 3 runs)" in seed_pairs([0, 1, 2], [0, 1, 5]).reason
    assert "no seed value" in seed_pairs([0, None], [0, 1]).reason
    assert "seed 1 is flown twice" in seed_pairs([1, 1], [1, 2]).reason
    # compare pairs by seed, whatever the order the runs come in
    interval, pairing = compare([10.0, 20.0, 30.0], [9.0, 19.5, 28.0], [2, 0, 1], [2, 0, 1])
    assert pairing.pairs is not None and interval.method == "paired t"
    interval, pairing = compare([20.0, 30.0, 10.0], [9.0, 19.5, 28.0], [0, 1, 2], [2, 0, 1])
    assert interval.estimate == pytest.approx(np.mean([20 - 19.5, 30 - 28.0, 10 - 9.0]))
    ref = stats.ttest_rel([20.0, 30.0, 10.0], [19.5, 28.0, 9.0]).confidence_interval()
    assert (interval.low, interval.high) == pytest.approx((ref.low, ref.high))
    interval, pairing = compare([10.0, 20.0], [9.0, 19.0, 28.0], [0, 1], [0, 1, 2])
    assert interval.method == "Welch t" and pairing.pairs is None
