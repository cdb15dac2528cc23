"""Claims adjudication: ACCEPT, REJECT or INCONCLUSIVE, through four lenses.

A claim (docs/architecture.md, "Claims") names a candidate variant, the incumbent, the
regime it will fly in, the metrics it claims to improve (with direction) and gates. Each
claim is looked at through four lenses, each reported with its reasons:

- **regime**: only runs whose record's ``regime`` matches the claim's regime are used, for
  the candidate and the incumbent alike. A claim whose candidate or incumbent has no usable
  run in that regime is never judged on a proxy (runs flown in another regime): the other
  lenses see no runs. A template with no regime keys judges a claim on all its runs.
- **performance**: per claimed metric, the improvement of the candidate's mean over the
  incumbent's mean (sign set by the direction, so > 0 is better), absolute and relative.
  When either side has several runs (seeds), a bootstrap confidence interval of that
  improvement (runs resampled with replacement within each variant, percentile interval,
  ``evidence.bootstrap`` resamples, numpy Generator seeded from the claim id and metric, so
  the verdict is reproducible). An improvement is *absent* when the point estimate is <= 0
  without a CI, or when the whole CI is <= 0.
- **safety margin**: every gate must hold on every in-regime run of the candidate (the worst
  run decides). Absolute gates compare with ``value``; relative gates with ``relative`` x the
  incumbent's mean.
- **evidence**: every involved run is ``ok`` (no damaged or failed log), every involved metric
  record has ``n >= evidence.min_samples``, a value, its coverage (no low coverage; a record of
  a folder before coverage: status ``ok``, no non-finite samples), the logged witnesses agree with the
  Pinocchio recomputation (``witness_check.flagged`` false), and no improvement CI straddles
  zero.

Decision rule (also written into every CLAIMS.md entry, :data:`RULE`):

1. any failed gate, or a claimed improvement that is not there -> **REJECT**;
2. otherwise a regime mismatch, missing or insufficient evidence (too few samples, damaged
   logs, witnesses disagreeing with the physics, a metric without a value), or an improvement
   CI straddling zero -> **INCONCLUSIVE**;
3. otherwise -> **ACCEPT**.

Each adjudication appends one timestamped entry per claim to the day folder's ``CLAIMS.md``
and ``claims.jsonl`` (append-only, locked, atomic) and writes ``verdicts.json`` in the
check-in folder for the report and the placer. The claims decided are those of the template
(or claims file) the user gives, else of the check-in's copy of its template
(:func:`claims_source` says which, in one line); each entry carries the hash of the file they
were read from, and an entry that adjudicates a claim of a check-in already adjudicated says
which earlier entry it supersedes (earlier entries are never rewritten).
"""
from __future__ import annotations

import hashlib
import json
import math
import operator
import re
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.contract.folder import Checkin, load_checkin
from analysis.contract.layout import CLAIMS_LOCK, LEDGER_JSONL, LEDGER_MD
from analysis.contract.records import (
    Adjudication,
    Decision,
    GateResult,
    ImprovementResult,
    ImprovementStatus,
    Lens,
    LensStatus,
    RunRecord,
    Verdict,
)
from analysis.errors import CheckinError
from analysis.fsutil import append_locked_many, atomic_write_many, clear_stale_temps, file_lock
from analysis.provenance import git_commit, now_iso, sha256_file, tool_version
from analysis.report.render import md_environment, render
from analysis.schema.claims import ClaimScope, ClaimSpec, Gate, load_claims, parse_claims
from analysis.schema.names import check_claim_names, claims_doc
from analysis.schema.template import load_template
from analysis.yamlio import Path_, YamlDoc

RULE = (
    "any failed gate or a claimed improvement that is not there -> REJECT; otherwise a regime "
    "mismatch, missing or insufficient evidence (samples, damaged logs, witnesses vs physics) "
    "or an improvement CI straddling zero -> INCONCLUSIVE; otherwise ACCEPT"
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
    """Claims that cannot be read or adjudicated (bad claims file, unknown operator...)."""


# --- claim specs ----------------------------------------------------------------------

def claim_specs(checkin: Checkin, claims_file: Path | None = None) -> list[ClaimSpec]:
    """The claims to adjudicate: ``claims_file`` if given, else the check-in's template's.

    The template is the check-in's own copy (``template.yaml``); a template that names a
    ``claims_file`` is read with the check-in's copy of it (``claims.yaml``).

    Raises:
        TemplateError: the template or the claims cannot be read (file:line: key path).
    """
    return list(claims_source(checkin, claims_file=claims_file).claims)


@dataclass(frozen=True)
class ClaimsSource:
    """The claims an adjudication decides and where they were read from: ``path`` (the
    template, or the claims file they are written in), the hashes its ledger entries carry,
    ``doc``/``base`` (their lines, for errors) and ``said``, one line naming them."""

    claims: tuple[ClaimSpec, ...]
    path: Path
    template_sha256: str
    claims_sha256: str | None
    doc: YamlDoc
    base: Path_
    said: str


def claims_source(checkin: Checkin, *, claims_file: Path | None = None, template: Path | None = None) -> ClaimsSource:
    """The claims to decide: those of ``claims_file``, or of the template ``template`` (its
    inline claims or its claims file), else of the check-in's copy of its template. Either is
    checked against the check-in's metrics and regime keys.

    Raises:
        ClaimsError: both ``claims_file`` and ``template`` given.
        TemplateError: the file or the claims cannot be read (file:line: key path).
    """
    if claims_file is not None and template is not None:
        raise ClaimsError("give the claims file (--claims) or the template (--template), not both")
    paths = checkin.paths
    copy = paths.claims_copy
    own = load_template(paths.template_copy, claims_file=copy if copy.is_file() else None)
    scope = own.claim_scope
    if claims_file is not None:
        doc, base = claims_doc(claims_file)
        file_sha = sha256_file(claims_file)
        return ClaimsSource(load_claims(claims_file, scope), Path(claims_file), checkin.manifest.template.sha256,
                            file_sha, doc, base, f"claims: {claims_file} (sha256 {file_sha[:12]})")
    if template is not None:
        given = load_template(template)
        scope = ClaimScope(metrics=scope.metrics, regime_keys=scope.regime_keys, incumbent=given.runs.incumbent)
        if given.claims_file is not None:
            doc, base = claims_doc(given.claims_file)
            claims = load_claims(given.claims_file, scope)
            sha: str | None = sha256_file(given.claims_file)
        else:
            doc, base, sha = given.doc, ("claims",), None
            raw = given.doc.data.get("claims") if isinstance(given.doc.data, dict) else None
            claims = parse_claims(given.doc, base, raw, scope) if raw is not None else ()
        said = f"claims: of {template} (sha256 {given.sha256[:12]})" + (f", in {given.claims_file}" if sha else "")
        return ClaimsSource(claims, given.claims_file or given.path, given.sha256, sha, doc, base, said)
    said = (f"claims: the check-in's copy of its template ({paths.template_copy}); to decide an edited template's, "
            "pass --template FILE")
    original = Path(checkin.manifest.template.path)
    if original.is_file() and _changed(original, checkin.manifest.template.sha256, own.claims_file, checkin):
        said += f" ({original} has changed since this check-in)"
    if own.claims_file is not None:
        doc, base = claims_doc(own.claims_file)
        cf = checkin.manifest.claims_file
        return ClaimsSource(own.claims, own.claims_file, checkin.manifest.template.sha256, cf.sha256 if cf else None,
                            doc, base, said)
    return ClaimsSource(own.claims, paths.template_copy, checkin.manifest.template.sha256, None, own.doc, ("claims",),
                        said)


def _changed(original: Path, sha: str, claims_copy: Path | None, checkin: Checkin) -> bool:
    """The template the check-in was made from (or its claims file) differs from its copy."""
    try:
        if sha256_file(original) != sha:
            return True
        cf = checkin.manifest.claims_file
        return cf is not None and Path(cf.path).is_file() and sha256_file(Path(cf.path)) != cf.sha256
    except (OSError, CheckinError):
        return False


# --- adjudication ---------------------------------------------------------------------

@dataclass
class _Context:
    checkin: Checkin
    spec: ClaimSpec
    incumbent: str
    regime: dict[str, str]
    cand_runs: list[RunRecord] = field(default_factory=list)   # in regime, any status
    inc_runs: list[RunRecord] = field(default_factory=list)
    improvements: list[ImprovementResult] = field(default_factory=list)
    gates: list[GateResult] = field(default_factory=list)

    @property
    def cand_ok(self) -> list[str]:
        return [r.run for r in self.cand_runs if r.status == "ok"]

    @property
    def inc_ok(self) -> list[str]:
        return [r.run for r in self.inc_runs if r.status == "ok"]


def normalise_regime_value(value: Any) -> str:
    """``True``/``"ON"``/``"on"`` -> ``"on"``; YAML 1.1 reads a bare ``on`` as True."""
    if isinstance(value, bool):
        return "on" if value else "off"
    return str(value).strip().lower()


def _in_regime(run: RunRecord, regime: dict[str, str]) -> bool:
    return all(normalise_regime_value(run.regime.get(k, "unknown")) == v for k, v in regime.items())


def _seed(claim_id: str, metric: str) -> int:
    return int(hashlib.sha256(f"{claim_id}/{metric}".encode()).hexdigest()[:16], 16)


def bootstrap_ci(cand: Sequence[float], inc: Sequence[float], sign: float, *, confidence: float,
                 resamples: int, seed: int) -> tuple[float, float]:
    """Percentile CI of ``sign * (mean(cand*) - mean(inc*))`` over bootstrap resamples.

    Each side is resampled with replacement within itself (a side with one run stays fixed).
    """
    rng = np.random.default_rng(seed)
    c = np.asarray(cand, dtype=float)
    i = np.asarray(inc, dtype=float)
    cm = c[rng.integers(0, c.size, size=(resamples, c.size))].mean(axis=1)
    im = i[rng.integers(0, i.size, size=(resamples, i.size))].mean(axis=1)
    diff = sign * (cm - im)
    alpha = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(diff, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def _improvement(ctx: _Context, metric: str, direction: str) -> ImprovementResult:
    if direction not in DIRECTIONS:
        raise ClaimsError(f"claim '{ctx.spec.id}': improves {metric}: direction '{direction}' is not one of {', '.join(DIRECTIONS)}")
    sign = DIRECTIONS[direction]
    cand = ctx.checkin.values(ctx.spec.candidate, metric, ctx.cand_ok)
    inc = ctx.checkin.values(ctx.incumbent, metric, ctx.inc_ok)
    if not cand or not inc:
        who = ctx.spec.candidate if not cand else ctx.incumbent
        return ImprovementResult(metric, direction, None, None, None, None, None, "missing",
                                 f"{metric}: no usable value for {who} in the claim's regime")
    cm, im = math.fsum(cand) / len(cand), math.fsum(inc) / len(inc)
    imp = sign * (cm - im)
    rel = imp / abs(im) if im != 0 else None
    change = f"{metric} ({direction} is better): {im:.4g} -> {cm:.4g}"
    change += f" ({sign * rel * 100:+.1f} %)" if rel is not None else ""
    ci = None
    status: ImprovementStatus
    if len(cand) > 1 or len(inc) > 1:
        ev = ctx.spec.evidence
        ci = bootstrap_ci(cand, inc, sign, confidence=float(ev.confidence), resamples=int(ev.bootstrap),
                          seed=_seed(ctx.spec.id, metric))
        ci_text = f"{ev.confidence:.0%} CI of the improvement [{ci[0]:.4g}, {ci[1]:.4g}] ({len(cand)} vs {len(inc)} runs)"
        if ci[0] > 0:
            status, reason = "improved", f"{change}; {ci_text} is above zero"
        elif ci[1] <= 0:
            status, reason = "absent", f"{change}; {ci_text} is at or below zero: no improvement"
        else:
            status, reason = "uncertain", f"{change}; {ci_text} straddles zero"
    elif imp > 0:
        status, reason = "improved", f"{change}: improved by {imp:.4g} (one run each, no CI)"
    else:
        status, reason = "absent", f"{change}: not improved (one run each)"
    return ImprovementResult(metric, direction, cm, im, imp, rel, ci, status, reason)


def _gate(ctx: _Context, gate: Gate) -> GateResult:
    if gate.op not in OPS:
        raise ClaimsError(f"claim '{ctx.spec.id}': gate {gate.metric}: operator '{gate.op}' is not one of {', '.join(OPS)}")
    compare, worst_of = OPS[gate.op]
    cand = ctx.checkin.values(ctx.spec.candidate, gate.metric, ctx.cand_ok)
    inc_mean = ctx.checkin.mean(ctx.incumbent, gate.metric, ctx.inc_ok) if ctx.inc_ok else None
    relative = gate.relative
    threshold: float | None
    if relative is not None:
        threshold = None if inc_mean is None else float(relative) * inc_mean
        bound = f"{relative:g} x incumbent {inc_mean:.4g} = {threshold:.4g}" if threshold is not None and inc_mean is not None \
            else f"{relative:g} x incumbent"
    else:
        threshold = None if gate.value is None else float(gate.value)
        bound = f"{threshold:.4g}" if threshold is not None else "?"
    if not cand or threshold is None:
        missing = ctx.spec.candidate if not cand else ctx.incumbent
        return GateResult(gate.metric, gate.op, threshold, None, relative, inc_mean, None,
                          f"gate {gate.metric} {gate.op} {bound}: no usable value for {missing} in the claim's regime")
    worst = worst_of(cand)
    passed = bool(compare(worst, threshold))
    runs = f"worst of {len(cand)} runs" if len(cand) > 1 else "1 run"
    verb = "holds" if passed else "FAILS"
    return GateResult(gate.metric, gate.op, threshold, worst, relative, inc_mean, passed,
                      f"gate {gate.metric} {gate.op} {bound} {verb}: {worst:.4g} ({runs})")


def _regime_text(run: RunRecord, keys: Sequence[str]) -> str:
    return ", ".join(f"{k}={run.regime.get(k, 'unknown')}" for k in keys)


def _lens_regime(ctx: _Context) -> Lens:
    keys = ctx.checkin.regime_keys
    if not keys:
        return Lens("regime", PASS, (f"no regime keys declared: judged on every run ({len(ctx.cand_ok)} "
                                     f"{ctx.spec.candidate}, {len(ctx.inc_ok)} {ctx.incumbent})",))
    if not ctx.regime:
        return Lens("regime", UNSURE, ("the claim does not state the regime it will fly in",))
    regime = ", ".join(f"{k}={v}" for k, v in ctx.regime.items())
    reasons: list[str] = []
    for variant, runs in ((ctx.spec.candidate, ctx.cand_runs), (ctx.incumbent, ctx.inc_runs)):
        all_runs = ctx.checkin.runs_of(variant)
        if not all_runs:
            reasons.append(f"no runs of variant {variant} in this check-in")
        elif not any(r.status == "ok" for r in runs):
            other = sorted({_regime_text(r, list(ctx.regime)) for r in all_runs})
            reasons.append(f"{variant} has no usable run with {regime} (its runs: {'; '.join(other)}); "
                           f"a claim for {regime} is never judged on a proxy")
    if reasons:
        return Lens("regime", UNSURE, tuple(reasons))
    return Lens("regime", PASS, (f"judged with {regime}: {len(ctx.cand_ok)} {ctx.spec.candidate} run(s), "
                                 f"{len(ctx.inc_ok)} {ctx.incumbent} run(s)",))


def _not_judged(ctx: _Context, name: str) -> Lens | None:
    """Performance and safety are not judged without usable runs of both sides in the regime."""
    if ctx.cand_ok and ctx.inc_ok:
        return None
    return Lens(name, UNSURE, ("not judged: no usable runs of both variants in the claimed regime (see regime)",))


def _lens_performance(ctx: _Context) -> Lens:
    if (skip := _not_judged(ctx, "performance")) is not None and ctx.improvements:
        return skip
    if not ctx.improvements:
        return Lens("performance", PASS, ("no improvement claimed",))
    reasons = tuple(i.reason for i in ctx.improvements)
    if any(i.status == "absent" for i in ctx.improvements):
        return Lens("performance", FAIL, tuple(i.reason for i in ctx.improvements if i.status == "absent"))
    if any(i.status == "missing" for i in ctx.improvements):
        return Lens("performance", UNSURE, tuple(i.reason for i in ctx.improvements if i.status == "missing"))
    return Lens("performance", PASS, reasons)


def _lens_safety(ctx: _Context) -> Lens:
    if (skip := _not_judged(ctx, "safety")) is not None and ctx.gates:
        return skip
    if not ctx.gates:
        return Lens("safety", PASS, ("no gates declared",))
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


def _lens_evidence(ctx: _Context) -> Lens:
    min_samples = ctx.spec.evidence.min_samples
    witnesses_declared = ctx.checkin.manifest.witness_check
    reasons: list[str] = []
    for run in [*ctx.cand_runs, *ctx.inc_runs]:
        if run.status != "ok":
            why = "; ".join(run.reasons) or "no reason given"
            reasons.append(f"run {run.run} is {run.status}: {why}")
            continue
        wc = run.witness_check
        if wc is None:
            if witnesses_declared:
                reasons.append(f"run {run.run}: logged witnesses were not checked against the Pinocchio recomputation")
        elif wc.flagged:
            reasons.append(f"run {run.run}: logged witnesses disagree with the Pinocchio recomputation "
                           f"({', '.join(wc.flagged)})")
    metrics = [i.metric for i in ctx.improvements] + [g.metric for g in ctx.gates]
    few: dict[tuple[str, int], list[str]] = {}
    for variant, runs in ((ctx.spec.candidate, ctx.cand_ok), (ctx.incumbent, ctx.inc_ok)):
        for metric in dict.fromkeys(metrics):
            for rec in ctx.checkin.records(variant, metric, runs):
                if rec.value is None:
                    reasons.append(f"{metric} of run {rec.run} has no value ({rec.status})")
                elif rec.low_coverage:  # (left out of the values too: contract.headline)
                    reasons.append(f"{metric} of run {rec.run}: low coverage: {rec.coverage:.3g} of window "
                                   f"'{rec.window}' had a value (< min_coverage {rec.min_coverage:g})")
                elif rec.status != "ok" and rec.coverage is None:  # measured: the coverage threshold decides
                    reasons.append(f"{metric} of run {rec.run}: {rec.status}")
                elif rec.n < min_samples:
                    few.setdefault((rec.run, rec.n), []).append(metric)
    reasons += [f"run {run}: {n} samples < min_samples {min_samples} for {', '.join(ms)}" for (run, n), ms in few.items()]
    reasons += [i.reason for i in ctx.improvements if i.status == "uncertain"]
    if not (ctx.cand_ok and ctx.inc_ok):
        reasons.append("not judged: no usable runs of both variants in the claimed regime (see regime)")
    if reasons:
        return Lens("evidence", UNSURE, tuple(reasons))
    n_runs = len(ctx.cand_ok) + len(ctx.inc_ok)
    checked = ", witnesses agree with the Pinocchio recomputation" if witnesses_declared else ""
    return Lens("evidence", PASS, (f"{n_runs} ok run(s), every involved metric has >= {min_samples} samples{checked}",))


#: the lenses, in report order
LENSES: dict[str, Callable[[_Context], Lens]] = {
    "regime": _lens_regime,
    "performance": _lens_performance,
    "safety": _lens_safety,
    "evidence": _lens_evidence,
}


def decide(lenses: Sequence[Lens]) -> tuple[Decision, tuple[str, ...]]:
    """The decision rule (:data:`RULE`) over the lenses: the verdict and its decisive reasons."""
    failed = [r for lens in lenses if lens.status == FAIL for r in lens.reasons]
    if failed:
        return REJECT, tuple(failed)
    unsure = list(dict.fromkeys(r for lens in lenses if lens.status == UNSURE for r in lens.reasons))
    if unsure:
        return INCONCLUSIVE, tuple(unsure)
    return ACCEPT, ("every claimed improvement is there, every gate holds, in the claimed regime, on sufficient evidence",)


def evaluate_claim(checkin: Checkin, spec: ClaimSpec) -> Verdict:
    """Adjudicate one claim on a loaded check-in; no file is written.

    With regime keys declared, only the runs in the claim's regime are used; with none, every
    run of the two variants.

    Raises:
        ClaimsError: the claim uses an unknown gate operator or direction, or names no incumbent.
    """
    incumbent = spec.incumbent or checkin.incumbent
    if not incumbent:
        raise ClaimsError(f"claim '{spec.id}': no incumbent named and the manifest has none")
    regime = {k: normalise_regime_value(v) for k, v in spec.regime.items()}
    ctx = _Context(checkin, spec, incumbent, regime)
    if regime or not checkin.regime_keys:
        ctx.cand_runs = [r for r in checkin.runs_of(spec.candidate) if _in_regime(r, regime)]
        ctx.inc_runs = [r for r in checkin.runs_of(ctx.incumbent) if _in_regime(r, regime)]
    ctx.improvements = [_improvement(ctx, i.metric, i.direction) for i in spec.improves]
    ctx.gates = [_gate(ctx, g) for g in spec.gates]
    lenses = tuple(fn(ctx) for fn in LENSES.values())
    verdict, reasons = decide(lenses)
    return Verdict(
        claim_id=spec.id, verdict=verdict, candidate=spec.candidate, incumbent=ctx.incumbent,
        regime=regime, reasons=reasons, lenses=lenses, gates=tuple(ctx.gates),
        improvements=tuple(ctx.improvements),
        candidate_runs=tuple(r.run for r in ctx.cand_runs),
        incumbent_runs=tuple(r.run for r in ctx.inc_runs),
        description=spec.description,
    )


def evaluate(checkin: Checkin, claims_file: Path | None = None) -> list[Verdict]:
    """Adjudicate every claim of a loaded check-in; no file is written."""
    return [evaluate_claim(checkin, spec) for spec in claim_specs(checkin, claims_file)]


def ledger_ref(checkin: Checkin) -> str:
    """How a ledger names the check-in it judged: relative to the ledger's folder when inside
    it (as in the dated layout), else absolute."""
    try:
        return str(checkin.path.resolve().relative_to(checkin.ledger_dir.resolve()))
    except ValueError:
        return str(checkin.path.resolve())


def adjudicate(checkin_dir: Path, *, claims_file: Path | None = None, template: Path | None = None,
               dry_run: bool = False) -> list[Verdict]:
    """Adjudicate a check-in's claims and record them.

    Appends one entry per claim to the check-in's day ledgers (``CLAIMS.md`` and
    ``claims.jsonl`` in its ``ledger_dir``; locked, atomic, earlier entries kept byte for byte)
    and writes ``checkin_dir/verdicts.json``. An entry for a claim this check-in's ledger has
    an entry for already says which one it supersedes.

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        claims_file: claims YAML to use instead of the template's.
        template: a template whose claims to decide instead of the check-in's copy's (an
            edited one); not together with ``claims_file``.
        dry_run: decide and return the verdicts; write and append nothing.

    Returns:
        The verdicts, in the order the claims are declared.

    Raises:
        CheckinError: (subclasses) a bad check-in folder, bad claims (a variant or regime value
            no run of the check-in has: at its line), an unwritable ledger.
    """
    checkin = load_checkin(checkin_dir, verify_figures=False)
    source = claims_source(checkin, claims_file=Path(claims_file) if claims_file else None,
                           template=Path(template) if template else None)
    check_claim_names(source.claims, source.doc, source.base, ((r.variant, r.regime) for r in checkin.runs),
                      what=f"the {len(checkin.runs)} run(s) of check-in {checkin.checkin_id}")
    verdicts = [evaluate_claim(checkin, spec) for spec in source.claims]
    if dry_run:
        return verdicts
    adj = Adjudication(id=uuid.uuid4().hex, time=now_iso(), checkin_id=checkin.checkin_id, experiment=checkin.experiment,
                       checkin=ledger_ref(checkin), template_sha256=source.template_sha256,
                       tool_version=tool_version(), git_commit=git_commit(), rule=RULE, verdicts=tuple(verdicts),
                       claims_from=str(source.path), claims_sha256=source.claims_sha256)
    day = checkin.ledger_dir
    verdicts_json = {checkin.paths.verdicts_json: (json.dumps(adj.to_dict(), indent=1, sort_keys=True) + "\n").encode()}
    meta = adj.meta()
    ledger = day / LEDGER_MD
    # one adjudication at a time per day: the header goes in once, and the two ledgers
    # receive entries in the same order. Both ledgers and verdicts.json are one update: a
    # full disk leaves all three as they were, so CLAIMS.md and claims.jsonl never disagree.
    with file_lock(day / CLAIMS_LOCK):
        clear_stale_temps(checkin.paths.verdicts_json)  # its writers all hold this lock
        if not verdicts:
            atomic_write_many(verdicts_json)
            return verdicts
        twin = day / LEDGER_JSONL
        records = _journal(twin)
        supersedes = {v.claim_id: _previous(records, meta, v.claim_id) for v in verdicts}
        entry = render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE,
                       supersedes=supersedes)
        lines = "".join(json.dumps({**meta, **v.to_dict(), "supersedes": supersedes[v.claim_id]}, sort_keys=True) + "\n"
                        for v in verdicts)
        entry = _unrecorded_entries(ledger, twin) + entry
        if not ledger.exists() or ledger.stat().st_size == 0:
            entry = render(md_environment(), "claims_header.md.j2", day=day.name, rule=RULE) + entry
        # claims.jsonl first: it is the journal CLAIMS.md is repaired from (above) when a
        # crash falls between the two renames
        append_locked_many({twin: lines, ledger: entry}, also=verdicts_json)
    return verdicts


_ENTRY_ID_RE = re.compile(r"<!-- adjudication (?P<id>[0-9a-f]{32}) -->")
#: what a ledger record says of the entry it supersedes
_SUPERSEDED_KEYS = ("adjudication_id", "time", "verdict", "template_sha256", "claims_sha256")


def _journal(twin: Path) -> list[dict[str, Any]]:
    """The records of claims.jsonl (none when it is missing or unreadable: that is said when
    it is written)."""
    try:
        text = twin.read_text(encoding="utf-8") if twin.is_file() else ""
        return [r for r in (json.loads(x) for x in text.splitlines() if x.strip()) if isinstance(r, dict)]
    except (OSError, ValueError):
        return []


def _previous(records: Sequence[dict[str, Any]], meta: dict[str, Any], claim_id: str) -> dict[str, Any] | None:
    """The latest ledger record of ``claim_id`` on the same check-in (its id and where the
    ledger names it): the entry a new one supersedes (it superseded any before it)."""
    for rec in reversed(records):
        if rec.get("claim_id") == claim_id and rec.get("checkin_id") == meta["checkin_id"] \
                and rec.get("checkin") == meta["checkin"] and rec.get("experiment") == meta["experiment"]:
            return {k: rec.get(k) for k in _SUPERSEDED_KEYS}
    return None


def _unrecorded_entries(ledger: Path, twin: Path) -> str:
    """CLAIMS.md entries for the claims.jsonl records it lacks, rendered from those records.

    A crash after claims.jsonl was renamed in but before CLAIMS.md leaves an adjudication in
    the journal only; the next adjudication (under the day's lock) writes its entry first.
    Entries are matched by the adjudication's unique id, which every CLAIMS.md entry carries
    in a comment (two adjudications in one second are still two).
    """
    try:
        md = ledger.read_text(encoding="utf-8") if ledger.is_file() else ""
        records = [json.loads(x) for x in twin.read_text(encoding="utf-8").splitlines() if x.strip()] \
            if twin.is_file() else []
    except (OSError, ValueError):
        return ""  # an unreadable ledger is reported when it is written
    have = {m["id"] for m in _ENTRY_ID_RE.finditer(md)}
    groups: dict[str, list[dict[str, Any]]] = {}
    for rec in records:
        if isinstance(rec, dict) and isinstance(rec.get("adjudication_id"), str) and rec["adjudication_id"] not in have:
            groups.setdefault(rec["adjudication_id"], []).append(rec)
    out = []
    for recs in groups.values():
        meta = {k: recs[0].get(k) for k in ("adjudication_id", "time", "checkin_id", "experiment", "checkin",
                                             "template_sha256", "tool_version", "git_commit", "rule", "claims_from",
                                             "claims_sha256")}
        try:
            verdicts = [Verdict.from_dict(r) for r in recs]
            supersedes = {r.get("claim_id"): r.get("supersedes") if isinstance(r.get("supersedes"), dict) else None
                          for r in recs}
            out.append(render(md_environment(), "claims_entry.md.j2", meta=meta, verdicts=verdicts, rule=RULE,
                              supersedes=supersedes))
        except CheckinError:
            continue  # a record this version cannot read stays in claims.jsonl only
    return "".join(out)
