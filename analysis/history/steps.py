"""Steps of an experiment's history, each with what changed on its night.

:func:`find` runs the rule of :mod:`analysis.history.detect` over every (variant, metric)
series of a :class:`~analysis.history.series.History` and names, for each step, the
differences between the last night before it and its first night: the template's sha256, the
commit of the tool that checked the nights in, and, for the step's variant, the commit of the
code that flew its runs (their metadata), its regime and every run parameter that differs
(:func:`variant_changes`).
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from analysis.contract.history import Change, Step, StepKind
from analysis.contract.records import Json
from analysis.history.detect import RULE, Rule, Series, find_steps
from analysis.history.series import History, Night
from analysis.history.store import Store


@dataclass(frozen=True)
class VariantRuns:
    """What a night's runs of one variant flew with: their parameters (merged over the runs,
    a later run's value winning as in the report), code commits and regimes."""

    params: dict[str, Json]
    code_commits: tuple[str, ...]
    regimes: tuple[str, ...]


def runs_by_variant(store: Store, key: str) -> dict[str, VariantRuns]:
    """Per variant, what the check-in ``key``'s runs flew with."""
    rows = store.query("""SELECT r.variant, r.code_commit, r.regime, p.params FROM runs r
                          LEFT JOIN params p ON p.params_sha256 = r.params_sha256
                          WHERE r.checkin_key = ? ORDER BY r.rowid""", [key])
    params: dict[str, dict[str, Json]] = {}
    commits: dict[str, set[str]] = {}
    regimes: dict[str, set[str]] = {}
    for variant, commit, regime, text in rows:
        params.setdefault(variant, {}).update(json.loads(text) if text else {})
        commits.setdefault(variant, set()).update([commit] if commit else [])
        regimes.setdefault(variant, set()).update([regime] if regime else [])
    return {v: VariantRuns(params[v], tuple(sorted(commits[v])), tuple(sorted(regimes[v]))) for v in params}


def _joined(items: tuple[str, ...]) -> str | None:
    return ",".join(items) if items else None


def variant_changes(before: VariantRuns | None, after: VariantRuns | None) -> list[Change]:
    """Parameters, code commits and regime that differ between two nights of one variant (a
    parameter absent on one side is None there)."""
    if before is None or after is None:
        return []
    out = []
    if before.code_commits != after.code_commits:
        out.append(Change("code commit", "", _joined(before.code_commits), _joined(after.code_commits)))
    if before.regimes != after.regimes:
        out.append(Change("regime", "", _joined(before.regimes), _joined(after.regimes)))
    for key in sorted(set(before.params) | set(after.params)):
        a, b = before.params.get(key), after.params.get(key)
        if json.dumps(a, sort_keys=True) != json.dumps(b, sort_keys=True):
            out.append(Change("parameter", key, a, b))
    return out


def checkin_changes(before: Night, after: Night) -> list[Change]:
    """What differs between two nights' check-ins as a whole: template and tool commit."""
    out = []
    if before.template_sha256 != after.template_sha256:
        out.append(Change("template", "", before.template_sha256, after.template_sha256))
    if before.git_commit != after.git_commit:
        out.append(Change("tool commit", "", before.git_commit, after.git_commit))
    return out


def kind_of(before: float, after: float, better: str | None) -> StepKind:
    if better == "lower":
        return "regression" if after > before else "improvement"
    if better == "higher":
        return "regression" if after < before else "improvement"
    return "change"


class _Runs:
    """``runs_by_variant`` per check-in, read once."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.cache: dict[str, dict[str, VariantRuns]] = {}

    def __call__(self, key: str) -> Mapping[str, VariantRuns]:
        if key not in self.cache:
            self.cache[key] = runs_by_variant(self.store, key)
        return self.cache[key]


def find(store: Store, hist: History, rule: Rule = RULE) -> list[Step]:
    """Every step of every (variant, metric) series of ``hist``, in night order, then variant
    and metric order."""
    keys: list[tuple[str, str]] = []
    series: list[Series] = []
    where: list[np.ndarray] = []
    for v in hist.variants:
        for m in hist.metrics:
            idx = np.flatnonzero(np.isfinite(hist.levels[v, m]))
            keys.append((v, m))
            where.append(idx)
            series.append(Series(hist.levels[v, m][idx], hist.counts[v, m][idx], hist.variances[v, m][idx]))
    runs = _Runs(store)
    out: list[tuple[int, int, Step]] = []
    for n, ((v, m), idx, shifts) in enumerate(zip(keys, where, find_steps(series, rule), strict=True)):
        for shift in shifts:
            night, prev = hist.nights[int(idx[shift.index])], hist.nights[int(idx[shift.index - 1])]
            better = hist.better.get(m)
            changes = checkin_changes(prev, night) + variant_changes(runs(prev.key).get(v), runs(night.key).get(v))
            step = Step(variant=v, metric=m, unit=hist.units.get(m, ""), night=night.night, checkin_id=night.checkin_id,
                        previous_night=prev.night, before=shift.before, after=shift.after, nights_before=shift.n_before,
                        nights_after=shift.n_after, noise=shift.noise, z=shift.z,
                        kind=kind_of(shift.before, shift.after, better), better=better, changes=tuple(changes))
            out.append((int(idx[shift.index]), n, step))
    return [s for _, _, s in sorted(out, key=lambda x: (x[0], x[1]))]
