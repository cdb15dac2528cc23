"""The headline value of a metric for a variant: the one definition every output renders.

The terminal table, the report's page 1, the wiki's evidence blocks, the wiki check, the
history and the HTML page all show "the value of metric M for variant V". They read it from
a :class:`Headline`, built here from the metric records (and the run records, for what a
value rests on), so no two outputs can disagree about a number or about how weak it is.

Today's rule: the mean over the variant's runs whose record has a finite value
(:attr:`MetricRecord.usable`), in record order, with the per-run values and the run ids kept
beside it so an output can show how many runs a number rests on.

Its spread (:meth:`Headline.interval`: the t-interval of the mean over those runs) and the
change against another variant's value (:func:`change`: paired by seed when both flew the same
seeds, else Welch) come from :mod:`analysis.inference`, the functions a verdict's intervals
come from, so a number and the verdict on it show the same uncertainty.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from analysis.contract.records import MetricRecord, RunRecord
from analysis.inference import DEFAULT_CONFIDENCE, Interval, compare, mean_interval


@dataclass(frozen=True)
class Headline:
    """One variant's value of one metric, with what it rests on."""

    variant: str
    metric: str
    value: float | None          # None: no run has a usable value
    values: tuple[float, ...]    # the per-run values the value is made of, in record order
    runs: tuple[str, ...]        # the ids of those runs
    n_runs: int                  # the variant's runs that have a record of the metric

    @property
    def n(self) -> int:
        """How many runs the value rests on."""
        return len(self.values)

    def interval(self, confidence: float = DEFAULT_CONFIDENCE) -> Interval | None:
        """The t-interval of the value (the mean of :attr:`values`); None below two runs."""
        return mean_interval(self.values, confidence)


def headline(records: Sequence[MetricRecord], variant: str, metric: str, *,
             runs: Mapping[str, RunRecord] | None = None, only: Iterable[str] | None = None) -> Headline:
    """The headline value of ``metric`` for ``variant`` from ``records``.

    Args:
        records: metric records (any variants and metrics; the matching ones are used).
        variant: the variant.
        metric: the metric.
        runs: the run records by id (what a value rests on: status, damage).
        only: restrict to these run ids (e.g. the runs of a claim's regime).

    Returns:
        The value, the per-run values and run ids it is made of, and the runs considered.
    """
    del runs  # the rule does not read run status yet
    wanted = None if only is None else set(only)
    mine = [m for m in records if m.variant == variant and m.metric == metric and (wanted is None or m.run in wanted)]
    used = [m for m in mine if m.usable and m.value is not None]
    values = tuple(float(m.value) for m in used if m.value is not None)
    value = math.fsum(values) / len(values) if values else None
    return Headline(variant=variant, metric=metric, value=value, values=values,
                    runs=tuple(m.run for m in used), n_runs=len(mine))


def change(candidate: Headline, reference: Headline, seeds: Mapping[str, object],
           confidence: float = DEFAULT_CONFIDENCE) -> Interval | None:
    """The interval of ``candidate.value - reference.value`` from the runs each rests on:
    paired by seed when both were flown on the same seed values (``seeds``: run id -> seed),
    else Welch's; None when a side rests on fewer than two runs."""
    if candidate.n < 1 or reference.n < 1:
        return None
    interval, _ = compare(candidate.values, reference.values, [seeds.get(r) for r in candidate.runs],
                          [seeds.get(r) for r in reference.runs], confidence)
    return interval
