"""The four lenses a claim is looked through, each with its status and reasons.

- **regime**: only runs whose ``regime`` matches the claim's count, for both variants; a
  claim whose candidate or incumbent has no usable run there is never judged on a proxy.
- **performance**: every claimed improvement's status (:func:`.rule.judge_improvement`).
- **safety**: every gate on every in-regime run of the candidate (the worst run decides).
- **evidence**: what the numbers rest on, one small check per concern in
  :data:`EVIDENCE_CHECKS` (a new concern is one more function there).
"""
from __future__ import annotations

from collections.abc import Callable

from analysis.adjudication.context import Context, regime_text
from analysis.adjudication.rule import FAIL, PASS, UNSURE
from analysis.contract.records import Lens, RunRecord


def _run_regime(run: RunRecord, keys: list[str]) -> str:
    return ", ".join(f"{k}={run.regime.get(k, 'unknown')}" for k in keys)


def lens_regime(ctx: Context) -> Lens:
    keys = ctx.checkin.regime_keys
    if not keys:
        return Lens("regime", PASS, (f"no regime keys declared: judged on every run ({len(ctx.cand_used)} "
                                     f"{ctx.spec.candidate}, {len(ctx.inc_used)} {ctx.incumbent})",))
    if not ctx.regime:
        return Lens("regime", UNSURE, ("the claim does not state the regime it will fly in",))
    regime = regime_text(ctx.regime)
    reasons: list[str] = []
    for variant, runs in ((ctx.spec.candidate, ctx.cand_runs), (ctx.incumbent, ctx.inc_runs)):
        all_runs = ctx.checkin.runs_of(variant)
        if not all_runs:
            reasons.append(f"no runs of variant {variant} in this check-in")
        elif not any(r.status == "ok" for r in runs):
            other = sorted({_run_regime(r, list(ctx.regime)) for r in all_runs})
            reasons.append(f"{variant} has no usable run with {regime} (its runs: {'; '.join(other)}); "
                           f"a claim for {regime} is never judged on a proxy")
    if reasons:
        return Lens("regime", UNSURE, tuple(reasons))
    return Lens("regime", PASS, (f"judged with {regime}: {len(ctx.cand_used)} {ctx.spec.candidate} run(s), "
                                 f"{len(ctx.inc_used)} {ctx.incumbent} run(s)",))


def _not_judged(ctx: Context, name: str) -> Lens | None:
    """Performance and safety are not judged without usable runs of both sides in the regime."""
    if ctx.cand_ok and ctx.inc_ok:
        return None
    return Lens(name, UNSURE, ("not judged: no usable runs of both variants in the claimed regime (see regime)",))


def lens_performance(ctx: Context) -> Lens:
    if not ctx.improvements:
        return Lens("performance", PASS, ("no improvement claimed",))
    if (skip := _not_judged(ctx, "performance")) is not None:
        return skip
    absent = [i.reason for i in ctx.improvements if i.status == "absent"]
    if absent:
        return Lens("performance", FAIL, tuple(absent))
    open_ = [i.reason for i in ctx.improvements if i.status != "improved"]
    if open_:
        return Lens("performance", UNSURE, tuple(open_))
    return Lens("performance", PASS, tuple(i.reason for i in ctx.improvements))


def lens_safety(ctx: Context) -> Lens:
    if not ctx.gates:
        return Lens("safety", PASS, ("no gates declared",))
    if (skip := _not_judged(ctx, "safety")) is not None:
        return skip
    failed = [g for g in ctx.gates if g.passed is False]
    if failed:
        reasons = [g.reason for g in failed]
        collapsed = [r for r in ctx.cand_runs if r.witness_check is not None and r.witness_check.collapse_together]
        for partner in dict.fromkeys(r.witness_check.partner for r in collapsed if r.witness_check):
            runs = [r.run for r in collapsed if r.witness_check and r.witness_check.partner == partner]
            reasons.append(f"s_min_J and {partner} recomputed from the logged configuration collapse together in "
                           f"{', '.join(runs)}: the singularity is physical")
        return Lens("safety", FAIL, tuple(reasons))
    if any(g.passed is None for g in ctx.gates):
        return Lens("safety", UNSURE, tuple(g.reason for g in ctx.gates if g.passed is None))
    return Lens("safety", PASS, tuple(g.reason for g in ctx.gates))


# --- evidence: one check per concern ---------------------------------------------------

def _runs_intact(ctx: Context) -> list[str]:
    """Every involved run is ``ok`` (no damaged or failed log)."""
    out = []
    for run in [*ctx.cand_runs, *ctx.inc_runs]:
        if run.status != "ok":
            out.append(f"run {run.run} is {run.status}: {'; '.join(run.reasons) or 'no reason given'}")
    return out


def _witnesses_agree(ctx: Context) -> list[str]:
    """The logged witnesses agree with the Pinocchio recomputation (when the template asks)."""
    out = []
    for run in [*ctx.cand_runs, *ctx.inc_runs]:
        if run.status != "ok":
            continue
        wc = run.witness_check
        if wc is None:
            if ctx.checkin.manifest.witness_check:
                out.append(f"run {run.run}: logged witnesses were not checked against the Pinocchio recomputation")
        elif wc.flagged:
            out.append(f"run {run.run}: logged witnesses disagree with the Pinocchio recomputation ({', '.join(wc.flagged)})")
    return out


def _records_sufficient(ctx: Context) -> list[str]:
    """Every involved metric record has a value, its coverage (no low coverage: it is left out of
    the values too, :mod:`analysis.contract.headline`; a record of a folder before coverage:
    status ``ok``) and ``>= min_samples`` samples."""
    min_samples = ctx.spec.evidence.min_samples
    out: list[str] = []
    few: dict[tuple[str, int], list[str]] = {}
    for variant, runs in ((ctx.spec.candidate, ctx.cand_ok), (ctx.incumbent, ctx.inc_ok)):
        for metric in ctx.metrics:
            for rec in ctx.checkin.records(variant, metric, runs):
                if rec.value is None:
                    out.append(f"{metric} of run {rec.run} has no value ({rec.status})")
                elif rec.low_coverage:
                    out.append(f"{metric} of run {rec.run}: low coverage: {rec.coverage:.3g} of window "
                               f"'{rec.window}' had a value (< min_coverage {rec.min_coverage:g})")
                elif rec.status != "ok" and rec.coverage is None:  # measured: the coverage threshold decides
                    out.append(f"{metric} of run {rec.run}: {rec.status}")
                elif rec.n < min_samples:
                    few.setdefault((rec.run, rec.n), []).append(metric)
    out += [f"run {run}: {n} samples < min_samples {min_samples} for {', '.join(ms)}" for (run, n), ms in few.items()]
    return out


def _enough_runs(ctx: Context) -> list[str]:
    """At least ``min_runs`` usable runs per side in the regime (one each: the spread is unknown):
    the runs the claim's numbers rest on (:meth:`.Context.used`), so the count is the intervals'."""
    need = ctx.spec.evidence.min_runs
    if not ctx.cand_ok or not ctx.inc_ok:
        return ["not judged: no usable runs of both variants in the claimed regime (see regime)"]
    n_c, n_i = len(ctx.cand_used), len(ctx.inc_used)
    if n_c == n_i == 1 and need > 1:
        return [f"one run each: the run-to-run spread is unknown (min_runs {need} per side)"]
    out = []
    for variant, ok, n in ((ctx.spec.candidate, ctx.cand_ok, n_c), (ctx.incumbent, ctx.inc_ok, n_i)):
        if n >= need:
            continue
        why = sorted({w for ws in ctx.left_out(variant, ok).values() for w in ws})
        left = f" ({len(ok) - n} more left out of its values: {', '.join(why)})" if len(ok) > n else ""
        out.append(f"{variant} has {n} usable run{'s' if n != 1 else ''} in the claimed regime{left}, "
                   f"fewer than min_runs {need}")
    return out


#: the evidence lens's checks, in report order: each gives the reasons the evidence is short
EVIDENCE_CHECKS: tuple[Callable[[Context], list[str]], ...] = (
    _runs_intact, _witnesses_agree, _records_sufficient, _enough_runs,
)


def lens_evidence(ctx: Context) -> Lens:
    reasons = list(dict.fromkeys(r for check in EVIDENCE_CHECKS for r in check(ctx)))
    if reasons:
        return Lens("evidence", UNSURE, tuple(reasons))
    n_c, n_i = len(ctx.cand_used), len(ctx.inc_used)
    checked = ", witnesses agree with the Pinocchio recomputation" if ctx.checkin.manifest.witness_check else ""
    return Lens("evidence", PASS, (f"{n_c} + {n_i} ok runs (min_runs {ctx.spec.evidence.min_runs} per side), every "
                                   f"involved metric has >= {ctx.spec.evidence.min_samples} samples{checked}",))


#: the lenses, in report order
LENSES: dict[str, Callable[[Context], Lens]] = {
    "regime": lens_regime,
    "performance": lens_performance,
    "safety": lens_safety,
    "evidence": lens_evidence,
}
