"""The headline value of a metric for a variant: the one definition every output renders.

The terminal table, the report's page 1, the wiki's evidence blocks, the wiki check, the
history and the HTML page all show "the value of metric M for variant V". They read it from
a :class:`Headline`, built here from the metric records and the run records, so no two
outputs can disagree about a number or about how weak it is.

The rule: the mean over the variant's runs whose record has a finite value
(:attr:`MetricRecord.usable`), in record order, **excluding** the runs that value would be
weak from (:func:`excluded_why`): a ``damaged`` run (its log lost data, so its numbers are
of part of the mission) and a record of **low coverage** (fewer of its window's clock
samples had a value than the metric asks for). A value is never weak silently: when it rests
on fewer than the variant's runs, every output shows the same mark (:func:`runs_mark`,
``2/3``: the runs it rests on, of the variant's runs) and says which runs were left out and
why (:attr:`Headline.excluded`, :func:`exclusion_note`). The history's level of a night
follows the same rule (``analysis.history`` stores :func:`excluded_why` with each record).

Its spread (:meth:`Headline.interval`: the t-interval of the mean over those runs) and the
change against another variant's value (:func:`change`: paired by seed when both flew the same
seeds, else Welch) come from :mod:`analysis.inference`, the functions a verdict's intervals
come from, so a number and the verdict on it show the same uncertainty.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from analysis.contract.records import MetricRecord, RunRecord
from analysis.inference import DEFAULT_CONFIDENCE, Interval, compare, mean_interval

#: Why a run's record is not in a headline value (the order outputs list them in).
DAMAGED, LOW_COVERAGE, NO_VALUE = "damaged", "low coverage", "no value"
EXCLUSION_KINDS = (DAMAGED, LOW_COVERAGE, NO_VALUE)


@dataclass(frozen=True)
class Exclusion:
    """One run of the variant left out of a headline value: why (one of :data:`EXCLUSION_KINDS`)
    and the detail (``coverage 0.62 < 0.95``, the record's status)."""

    run: str
    why: str
    detail: str = ""


@dataclass(frozen=True)
class Headline:
    """One variant's value of one metric, with what it rests on."""

    variant: str
    metric: str
    value: float | None          # None: no run has a usable value
    values: tuple[float, ...]    # the per-run values the value is made of, in record order
    runs: tuple[str, ...]        # the ids of those runs
    n_runs: int                  # the variant's runs that have a record of the metric
    excluded: tuple[Exclusion, ...] = ()   # the others, with why

    @property
    def n(self) -> int:
        """How many runs the value rests on."""
        return len(self.values)

    @property
    def weak(self) -> bool:
        """The value rests on fewer than the variant's runs (some were left out)."""
        return bool(self.excluded)

    @property
    def mark(self) -> str:
        """``k/n`` when the value rests on k of the variant's n runs (k < n), else ``""``."""
        return runs_mark(self.n, self.n_runs)

    def interval(self, confidence: float = DEFAULT_CONFIDENCE) -> Interval | None:
        """The t-interval of the value (the mean of :attr:`values`); None below two runs."""
        return mean_interval(self.values, confidence)


def excluded_why(record: MetricRecord, run: RunRecord | None) -> str | None:
    """Why ``record`` is not in its variant's headline value (None: it is).

    A record without a finite value (the run failed, its window was empty) has none to give;
    a ``damaged`` run's records and a record of low coverage are left out so the value is
    never made of part of a mission.
    """
    if not record.usable:
        return NO_VALUE
    if run is not None and run.status == "damaged":
        return DAMAGED
    if record.low_coverage:
        return LOW_COVERAGE
    return None


def _detail(record: MetricRecord, why: str) -> str:
    if why == LOW_COVERAGE and record.coverage is not None and record.min_coverage is not None:
        return f"coverage {record.coverage:.3g} < {record.min_coverage:g}"
    return record.status if why == NO_VALUE else ""


def headline(records: Sequence[MetricRecord], variant: str, metric: str, *,
             runs: Mapping[str, RunRecord] | None = None, only: Iterable[str] | None = None) -> Headline:
    """The headline value of ``metric`` for ``variant`` from ``records``.

    Args:
        records: metric records (any variants and metrics; the matching ones are used).
        variant: the variant.
        metric: the metric.
        runs: the run records by id (what a value rests on: a damaged run is left out).
        only: restrict to these run ids (e.g. the runs of a claim's regime).

    Returns:
        The value, the per-run values and run ids it is made of, the runs considered and those
        left out (with why).
    """
    wanted = None if only is None else set(only)
    by_id = runs or {}
    mine = [m for m in records if m.variant == variant and m.metric == metric and (wanted is None or m.run in wanted)]
    used: list[MetricRecord] = []
    excluded: list[Exclusion] = []
    for m in mine:
        why = excluded_why(m, by_id.get(m.run))
        if why is None:
            used.append(m)
        else:
            excluded.append(Exclusion(m.run, why, _detail(m, why)))
    values = tuple(float(m.value) for m in used if m.value is not None)
    value = math.fsum(values) / len(values) if values else None
    return Headline(variant=variant, metric=metric, value=value, values=values,
                    runs=tuple(m.run for m in used), n_runs=len(mine), excluded=tuple(excluded))


def runs_mark(used: int, considered: int) -> str:
    """The mark of a value resting on ``used`` of ``considered`` runs: ``2/3``, or ``""`` when
    it rests on all of them. The history's levels use it too."""
    return f"{used}/{considered}" if used < considered else ""


def with_mark(text: str, mark: str) -> str:
    """A formatted value with its mark: ``0.0868 (2/3)``; ``text`` alone when unmarked."""
    return f"{text} ({mark})" if mark else text


def exclusion_counts(excluded: Iterable[Exclusion]) -> str:
    """``1 damaged, 1 low coverage``: how many runs were left out, by why."""
    counts: dict[str, int] = {}
    for e in excluded:
        counts[e.why] = counts.get(e.why, 0) + 1
    return ", ".join(f"{counts[k]} {k}" for k in EXCLUSION_KINDS if k in counts)


def exclusion_note(heads: Iterable[Headline], name: Callable[[str], str] = str, *,
                   run_name: Callable[[str], str] = str) -> list[str]:
    """One line per run left out of any of ``heads``, the same words in every output:
    ``run r7 (low_onset): low coverage: pe_p99, pe_median (coverage 0.62 < 0.95)``
    (``name``, ``run_name``: how the output prints a variant's name and a run's id)."""
    out: dict[tuple[str, str, str], dict[str, list[str]]] = {}
    for h in heads:
        for e in h.excluded:
            detail = e.detail if e.why == LOW_COVERAGE else ""
            out.setdefault((e.run, h.variant, e.why), {}).setdefault(detail, []).append(h.metric)
    lines = []
    for (run, variant, why), by_detail in out.items():
        parts = [", ".join(metrics) + (f" ({detail})" if detail else "") for detail, metrics in by_detail.items()]
        lines.append(f"run {run_name(run)} ({name(variant)}): {why}: {'; '.join(parts)}")
    return lines


#: The legend every output prints under a table with a marked value.
MARK_LEGEND = ("k/n: the value rests on k of the n runs of the variant; the others are left out: damaged (their log "
               "lost data), low coverage (too few clock samples of the window had a value) or no value")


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
