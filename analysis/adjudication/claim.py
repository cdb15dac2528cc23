"""One claim's verdict on a loaded check-in: its runs, improvements, gates, lenses, decision.

:func:`evaluate_claim` writes nothing; the ledgers (CLAIMS.md, claims.jsonl, verdicts.json)
are the report stage's (:mod:`analysis.report.claims`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from analysis.adjudication.context import Context, in_regime, normalise_regime_value, regime_text
from analysis.adjudication.lenses import LENSES, lens_performance, lens_safety
from analysis.adjudication.rule import (
    DIRECTIONS,
    INCONCLUSIVE,
    OPS,
    UNSURE,
    ClaimsError,
    decide,
    judge_gate,
    judge_improvement,
    threshold_of,
)
from analysis.contract.folder import Checkin
from analysis.contract.records import GateResult, ImprovementResult, ProxyView, Verdict
from analysis.schema.claims import ClaimSpec, Gate, Improve


def _num(x: float) -> str:
    return f"{x:.4g}"


def _runs_text(n: tuple[int, int], paired: bool) -> str:
    return f"{n[0]} seeds" if paired else f"{n[0]} vs {n[1]} runs"


def improvement(ctx: Context, claimed: Improve) -> ImprovementResult:
    """One claimed improvement judged on the runs the claim's numbers rest on
    (:meth:`.Context.used`, :func:`.rule.judge_improvement`).

    Raises:
        ClaimsError: an unknown direction, a percentage min_effect of an incumbent that is 0.
    """
    metric, direction = claimed.metric, claimed.direction
    if direction not in DIRECTIONS:
        raise ClaimsError(f"claim '{ctx.spec.id}': improves {metric}: direction '{direction}' is not one of {', '.join(DIRECTIONS)}")
    sign = DIRECTIONS[direction]
    cand, cand_seeds = ctx.values(ctx.spec.candidate, metric, ctx.cand_used)
    inc, inc_seeds = ctx.values(ctx.incumbent, metric, ctx.inc_used)
    effect_text = claimed.min_effect.text
    if not cand or not inc:
        who = ctx.spec.candidate if not cand else ctx.incumbent
        return ImprovementResult(metric, direction, None, None, None, None, None, "missing",
                                 f"{metric}: no usable value for {who} in the claim's regime", min_effect_text=effect_text,
                                 n_candidate=len(cand), n_incumbent=len(inc))
    cm, im = math.fsum(cand) / len(cand), math.fsum(inc) / len(inc)
    threshold = threshold_of(claimed.min_effect, im, metric)
    ev = ctx.spec.evidence
    call = judge_improvement(cand, inc, cand_seeds, inc_seeds, sign=sign, threshold=threshold,
                             confidence=float(ev.confidence), min_runs=ev.min_runs)
    imp = sign * (cm - im)
    rel = imp / abs(im) if im != 0 else None
    unit = ctx.checkin.unit(metric)
    unit = f" {unit}" if unit and unit != "1" else ""
    change = f"{metric} ({direction} is better): {im:.4g} -> {cm:.4g}"
    change += f" ({sign * rel * 100:+.1f} %)" if rel is not None else ""
    bar = f"min_effect {effect_text}" + (f" = {_num(threshold)}{unit}" if claimed.min_effect.relative else unit)
    iv = call.interval
    if iv is None:
        if len(cand) == 1 and len(inc) == 1:
            reason = f"{change}: one run each, so no interval"
        else:
            lone = ctx.spec.candidate if len(cand) < 2 else ctx.incumbent
            reason = f"{change}: {lone} has one usable run: its run-to-run spread is unknown"
    else:
        ci = (f"{ev.confidence * 100:g} % interval of the improvement [{_num(iv.low)}, {_num(iv.high)}]{unit} "
              f"({iv.method}, {_runs_text(call.n, iv.paired)})")
        needed = (f"; about {call.runs_needed} runs per side would likely decide it" if call.runs_needed is not None
                  else "; the improvement sits at min_effect: no number of runs would likely decide it")
        if call.status == "improved":
            reason = f"{change}: improved beyond {bar} ({ci} lies above it)"
        elif call.status == "absent":
            reason = f"{change}: no improvement that counts ({ci} lies below {bar})"
        elif call.status == "too_few_runs":
            reason = (f"{change}: beyond {bar}, but on fewer than min_runs {ev.min_runs} runs per side ({ci})"
                      f"{needed}")
        else:
            where = "straddles zero and " if iv.low <= 0 <= iv.high and threshold > 0 else ""
            reason = f"{change}: may be less than what counts ({ci} {where}contains {bar}){needed}"
    return ImprovementResult(
        metric, direction, cm, im, imp, rel, None if iv is None else (iv.low, iv.high), call.status, reason,
        method=None if iv is None else iv.method, paired=call.pairing.pairs is not None and iv is not None,
        pairing=call.pairing.reason, n_candidate=call.n[0], n_incumbent=call.n[1], min_effect=threshold,
        min_effect_text=effect_text, confidence=float(ev.confidence), runs_needed=call.runs_needed)


def gate(ctx: Context, claimed: Gate) -> GateResult:
    """One gate on every ``ok`` in-regime run of the candidate with a usable value of the
    gate's metric (its own Headline: not damaged, a value, coverage): the worst run decides.
    Not only :meth:`.Context.used`: a run whose value of another metric is weak still has a
    measured value of this one, and a bound broken there is a REJECT (leaving the run out would
    turn it into an INCONCLUSIVE that never names the broken bound).

    Raises:
        ClaimsError: an unknown operator.
    """
    if claimed.op not in OPS:
        raise ClaimsError(f"claim '{ctx.spec.id}': gate {claimed.metric}: operator '{claimed.op}' is not one of {', '.join(OPS)}")
    cand, _ = ctx.values(ctx.spec.candidate, claimed.metric, ctx.cand_ok)
    inc_mean = ctx.checkin.mean(ctx.incumbent, claimed.metric, ctx.inc_ok) if ctx.inc_ok else None
    relative = claimed.relative
    threshold: float | None
    if relative is not None:
        threshold = None if inc_mean is None else float(relative) * inc_mean
        bound = f"{relative:g} x incumbent {inc_mean:.4g} = {threshold:.4g}" if threshold is not None and inc_mean is not None \
            else f"{relative:g} x incumbent"
    else:
        threshold = None if claimed.value is None else float(claimed.value)
        bound = f"{threshold:.4g}" if threshold is not None else "?"
    if not cand or threshold is None:
        missing = ctx.spec.candidate if not cand else ctx.incumbent
        return GateResult(claimed.metric, claimed.op, threshold, None, relative, inc_mean, None,
                          f"gate {claimed.metric} {claimed.op} {bound}: no usable value for {missing} in the claim's regime")
    passed, worst = judge_gate(claimed.op, cand, threshold)
    runs = f"worst of {len(cand)} runs" if len(cand) > 1 else "1 run"
    verb = "holds" if passed else "FAILS"
    return GateResult(claimed.metric, claimed.op, threshold, worst, relative, inc_mean, passed,
                      f"gate {claimed.metric} {claimed.op} {bound} {verb}: {worst:.4g} ({runs})")


def _judge(ctx: Context) -> None:
    ctx.improvements = [improvement(ctx, i) for i in ctx.spec.improves]
    ctx.gates = [gate(ctx, g) for g in ctx.spec.gates]


def _proxy_regime(checkin: Checkin, ctx: Context) -> dict[str, str] | None:
    """The other regime both variants have usable runs in (the most runs; the first seen on a tie)."""
    counts: dict[tuple[str, ...], int] = {}
    keys = list(ctx.regime)
    mine = tuple(ctx.regime[k] for k in keys)
    for variant in (ctx.spec.candidate, ctx.incumbent):
        for regime in dict.fromkeys(tuple(normalise_regime_value(r.regime.get(k, "unknown")) for k in keys)
                                    for r in checkin.runs_of(variant) if r.status == "ok"):
            counts[regime] = counts.get(regime, 0) + 1
    shared = [r for r, c in counts.items() if c == 2 and r != mine]
    if not shared:
        return None

    def size(regime: tuple[str, ...]) -> int:
        return sum(1 for v in (ctx.spec.candidate, ctx.incumbent) for r in checkin.runs_of(v)
                   if r.status == "ok" and in_regime(r, dict(zip(keys, regime, strict=True))))
    best = max(shared, key=size)
    return dict(zip(keys, best, strict=True))


def _proxy(checkin: Checkin, ctx: Context) -> ProxyView | None:
    """What performance and safety would say on the variants' runs in another regime, when the
    claim's regime has none of one side's: the same functions as the verdict's, never used to
    decide."""
    if not ctx.regime or (ctx.cand_ok and ctx.inc_ok):
        return None
    other = _proxy_regime(checkin, ctx)
    if other is None:
        return None
    proxy = Context(checkin, ctx.spec, ctx.incumbent, other,
                    cand_runs=[r for r in checkin.runs_of(ctx.spec.candidate) if in_regime(r, other)],
                    inc_runs=[r for r in checkin.runs_of(ctx.incumbent) if in_regime(r, other)])
    try:
        _judge(proxy)
    except ClaimsError as err:  # e.g. a percentage of an incumbent that is 0 there: no view, said why
        return ProxyView(other, tuple(proxy.cand_used), tuple(proxy.inc_used), (), (), (),
                         f"flown with {regime_text(other)}, while the claim is for {regime_text(ctx.regime)} "
                         f"(not computed there: {err})")
    lenses = (lens_performance(proxy), lens_safety(proxy))
    return ProxyView(other, tuple(proxy.cand_used), tuple(proxy.inc_used), lenses, tuple(proxy.improvements),
                     tuple(proxy.gates), f"flown with {regime_text(other)}, while the claim is for {regime_text(ctx.regime)}: "
                                         "a claim is never judged on a proxy regime")


def _runs_needed(ctx: Context, verdict: str) -> int | None:
    """Runs per side that would likely decide an undecided claim: the most any open improvement
    needs; None when a spread is unknown (one run a side) or the claim is not short of runs."""
    if verdict != INCONCLUSIVE or not (ctx.cand_used and ctx.inc_used):
        return None
    open_ = [i for i in ctx.improvements if i.status in ("uncertain", "too_few_runs")]
    if any(i.runs_needed is None for i in open_):
        return None
    needs = [i.runs_needed for i in open_ if i.runs_needed is not None]
    short = min(len(ctx.cand_used), len(ctx.inc_used)) < ctx.spec.evidence.min_runs
    if needs:
        return max(needs)
    return ctx.spec.evidence.min_runs if short else None


def evaluate_claim(checkin: Checkin, spec: ClaimSpec) -> Verdict:
    """Adjudicate one claim on a loaded check-in; no file is written.

    With regime keys declared, only the runs in the claim's regime are used; with none, every
    run of the two variants. A claim whose side has no usable run in its regime also carries
    what its variants' runs in another regime show (:class:`ProxyView`, not used to decide).

    Raises:
        ClaimsError: an unknown gate operator or direction, no incumbent, a percentage
            min_effect of an incumbent that is 0 (naming the file, line and key).
    """
    incumbent = spec.incumbent or checkin.incumbent
    if not incumbent:
        raise ClaimsError(f"claim '{spec.id}': no incumbent named and the manifest has none")
    regime = {k: normalise_regime_value(v) for k, v in spec.regime.items()}
    ctx = Context(checkin, spec, incumbent, regime)
    if regime or not checkin.regime_keys:
        ctx.cand_runs = [r for r in checkin.runs_of(spec.candidate) if in_regime(r, regime)]
        ctx.inc_runs = [r for r in checkin.runs_of(ctx.incumbent) if in_regime(r, regime)]
    _judge(ctx)
    lenses = tuple(fn(ctx) for fn in LENSES.values())
    accepted = (f"every claimed improvement is larger than its min_effect and every gate holds on every run, in "
                f"{regime_text(regime) or 'every regime'}, on {len(ctx.cand_used)} vs {len(ctx.inc_used)} runs")
    verdict, reasons = decide(lenses, accepted)
    regime_lens = lenses[0]
    proxy = _proxy(checkin, ctx) if regime_lens.status == UNSURE else None
    return Verdict(
        claim_id=spec.id, verdict=verdict, candidate=spec.candidate, incumbent=ctx.incumbent,
        regime=regime, reasons=reasons, lenses=lenses, gates=tuple(ctx.gates),
        improvements=tuple(ctx.improvements),
        candidate_runs=tuple(r.run for r in ctx.cand_runs),
        incumbent_runs=tuple(r.run for r in ctx.inc_runs),
        description=spec.description, min_runs=spec.evidence.min_runs,
        runs_needed=_runs_needed(ctx, verdict), proxy=proxy,
    )


def evaluate_claims(checkin: Checkin, specs: Sequence[ClaimSpec]) -> list[Verdict]:
    """Every claim of ``specs`` on a loaded check-in, in order; no file is written."""
    return [evaluate_claim(checkin, spec) for spec in specs]
