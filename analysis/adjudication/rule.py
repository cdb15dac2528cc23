"""The decision rule over the inference's results: an improvement's status, a gate, a verdict.

Plain functions of numbers (no check-in), so the calibration battery (tests/adjudication,
bench/bench_calibration.py) drives exactly the rule a verdict uses:

- :func:`judge_improvement`: the interval of ``sign * (candidate - incumbent)`` (paired by
  seed, else Welch; :func:`analysis.inference.compare`) against the minimum effect ``m``:
  *improved* when its low bound is above ``m`` on at least ``min_runs`` runs per side,
  *absent* when its high bound is below ``m``, *uncertain* when it contains ``m``,
  *too_few_runs* with fewer than two runs a side (no spread, no interval) or an interval
  above ``m`` on fewer than ``min_runs``; undecided, the runs per side that would likely
  decide it (:func:`analysis.inference.runs_needed`).
- :func:`judge_gate`: the worst run decides.
- :func:`decide`: the verdict over the lenses (:data:`RULE`).
"""
from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from analysis.contract.records import Decision, ImprovementStatus, Lens, LensStatus, Verdict
from analysis.errors import CheckinError
from analysis.inference import Interval, Pairing, compare, runs_needed
from analysis.schema.claims import MinEffect

RULE = (
    "an improvement counts when the interval of candidate minus incumbent at the claim's confidence (95 %; "
    "paired t over the seeds both flew, else Welch t) lies above its min_effect (default 5 % of the incumbent's "
    "value); it is absent when the interval lies wholly below min_effect. Any failed gate (the worst run decides) "
    "or an absent improvement -> REJECT; otherwise fewer than min_runs (default 3) usable runs per side, an "
    "interval containing min_effect, a regime mismatch (never a proxy), damaged logs, too few samples or "
    "witnesses against the physics -> INCONCLUSIVE; otherwise ACCEPT. Every claimed improvement must hold (an "
    "intersection-union test: no multiplicity correction is needed)"
)
ACCEPT: Decision = "ACCEPT"
REJECT: Decision = "REJECT"
INCONCLUSIVE: Decision = "INCONCLUSIVE"
PASS: LensStatus = "pass"
FAIL: LensStatus = "fail"
UNSURE: LensStatus = "inconclusive"

#: gate operator -> (comparison, the worst run's value among several)
OPS: dict[str, tuple[Callable[[float, float], bool], Callable[..., float]]] = {
    "<=": (operator.le, max), "<": (operator.lt, max),
    ">=": (operator.ge, min), ">": (operator.gt, min),
}
#: improvement direction -> sign that makes "better" positive: improvement = sign * (cand - inc)
DIRECTIONS = {"lower": -1.0, "higher": 1.0}


class ClaimsError(CheckinError):
    """A claim that cannot be adjudicated as written (a percentage of an incumbent that is 0,
    an unknown gate operator or direction, no incumbent)."""


@dataclass(frozen=True)
class ImprovementCall:
    """What the rule makes of one claimed improvement's numbers."""

    status: ImprovementStatus
    interval: Interval | None        # of the improvement (> 0 better), None below two runs a side
    pairing: Pairing
    threshold: float                 # the minimum effect in the metric's unit
    n: tuple[int, int]               # runs per side the values rest on (paired: the pairs)
    runs_needed: int | None          # undecided: runs per side that would likely decide it


def threshold_of(min_effect: MinEffect, incumbent_mean: float, metric: str) -> float:
    """The minimum effect in the metric's unit.

    Raises:
        ClaimsError: a percentage of an incumbent whose value is 0 (naming where it was written).
    """
    if min_effect.relative and incumbent_mean == 0:
        where = min_effect.at or f"min_effect of {metric}"
        raise ClaimsError(f"{where}: min_effect {min_effect.text} is a percentage of the incumbent's {metric}, which is 0 "
                          "in this check-in: give an absolute min_effect in the metric's unit (e.g. min_effect: 0.001)")
    return min_effect.threshold(incumbent_mean)


def judge_improvement(candidate: Sequence[float], incumbent: Sequence[float], cand_seeds: Sequence[object],
                      inc_seeds: Sequence[object], *, sign: float, threshold: float, confidence: float,
                      min_runs: int) -> ImprovementCall:
    """The rule for one claimed improvement over plain numbers (see the module docstring).

    Args:
        candidate, incumbent: each side's per-run values (at least one each).
        cand_seeds, inc_seeds: the seed each value was flown on (pairs the runs when both
            sides flew the same seeds).
        sign: +1 when higher is better, -1 when lower is.
        threshold: the minimum effect in the metric's unit (>= 0).
        confidence: of the interval (two-sided).
        min_runs: runs per side an improvement needs to count.
    """
    interval, pairing = compare([sign * x for x in candidate], [sign * x for x in incumbent], cand_seeds, inc_seeds,
                                confidence)
    n = (len(pairing.pairs),) * 2 if pairing.pairs is not None else (len(candidate), len(incumbent))
    status: ImprovementStatus
    if interval is None:
        status = "too_few_runs"
    elif interval.high < threshold:
        status = "absent"
    elif interval.low > threshold:
        status = "improved" if min(n) >= min_runs else "too_few_runs"
    else:
        status = "uncertain"
    needed = None
    if interval is not None and status in ("uncertain", "too_few_runs"):
        needed = runs_needed(interval.estimate, threshold, interval.sd, paired=interval.paired, confidence=confidence,
                             at_least=max(min_runs, 2))
    return ImprovementCall(status, interval, pairing, threshold, (int(n[0]), int(n[1])), needed)


def judge_gate(op: str, values: Sequence[float], threshold: float) -> tuple[bool, float]:
    """Whether a gate holds on every run: the worst run's value (largest for ``<=``/``<``,
    smallest for ``>=``/``>``) against ``threshold``; and that value.

    Raises:
        ClaimsError: an unknown operator, no values.
    """
    if op not in OPS:
        raise ClaimsError(f"gate operator '{op}' is not one of {', '.join(OPS)}")
    if not values:
        raise ClaimsError("a gate needs at least one value")
    compare_, worst_of = OPS[op]
    worst = float(worst_of(values))
    return bool(compare_(worst, threshold)), worst


def decide(lenses: Sequence[Lens], accepted: str = "") -> tuple[Decision, tuple[str, ...]]:
    """The decision rule (:data:`RULE`) over the lenses: the verdict and its decisive reasons
    (``accepted``: the reason an ACCEPT gives)."""
    failed = [r for lens in lenses if lens.status == FAIL for r in lens.reasons]
    if failed:
        return REJECT, tuple(failed)
    unsure = list(dict.fromkeys(r for lens in lenses if lens.status == UNSURE for r in lens.reasons))
    if unsure:
        return INCONCLUSIVE, tuple(unsure)
    return ACCEPT, (accepted or "every claimed improvement is larger than its min_effect, every gate holds on every "
                    "run, in the claimed regime, on sufficient evidence",)


def runs_needed_text(verdict: Verdict) -> str:
    """What an undecided claim needs, in words ("" when runs would not decide it: a regime
    mismatch, damaged logs): the runs per side that would likely decide it, or, with a spread
    still unknown (one run a side), the ``min_runs`` to fly first."""
    if verdict.verdict != INCONCLUSIVE:
        return ""
    if verdict.runs_needed is not None:
        return f"about {verdict.runs_needed} runs per side would likely decide it"
    unknown = any(i.status == "too_few_runs" and i.ci is None for i in verdict.improvements)
    if unknown and verdict.min_runs:
        return f"fly at least {verdict.min_runs} runs per side to decide it"
    return ""


def verdict_text(verdict: Verdict) -> str:
    """A verdict's reasons on one line, with what an undecided claim needs when they do not say it."""
    text = "; ".join(verdict.reasons)
    needed = runs_needed_text(verdict)
    return f"{text}; {needed}" if needed and needed not in text else text
