"""Adjudication: a claim's verdict, ACCEPT, REJECT or INCONCLUSIVE, from a loaded check-in.

The stage between the check-in contract and its outputs. Two jobs that change for different
reasons: the *inference* (:mod:`analysis.inference`: the interval of the improvement, paired by
seed or Welch, and the runs a decision would need) and, here, the *decision rule* over its
results (:mod:`.rule`): the minimum effect, ``min_runs``, gates where the worst run decides, the
four lenses (:mod:`.lenses`) and the verdict (:func:`.claim.evaluate_claim`). Nothing here
writes a file: the ledgers are :mod:`analysis.report.claims`'.

The rule (:data:`RULE`, written into every CLAIMS.md entry):

1. an improvement counts when the interval of ``candidate - incumbent`` (signed so that > 0 is
   better) at the claim's confidence lies above its ``min_effect`` (default 5 % of the
   incumbent's value); it is absent when the interval lies wholly below ``min_effect``;
2. any failed gate (the worst run decides) or an absent improvement -> **REJECT**;
3. otherwise fewer than ``min_runs`` usable runs per side (default 3; one run each: the spread
   is unknown), an interval containing ``min_effect``, a regime mismatch, damaged logs, too few
   samples or witnesses against the physics -> **INCONCLUSIVE**, with the runs per side that
   would likely decide it;
4. otherwise -> **ACCEPT**.

Every claimed improvement must hold: ACCEPT rejects the null "some improvement is at most its
min_effect" only when each one's own interval does (an intersection-union test, Berger 1982), so
its false-accept rate is at most that of one interval, ``(1 - confidence) / 2``, without a
multiplicity correction.
"""
from __future__ import annotations

from analysis.adjudication.claim import evaluate_claim, evaluate_claims
from analysis.adjudication.context import normalise_regime_value
from analysis.adjudication.lenses import EVIDENCE_CHECKS, LENSES
from analysis.adjudication.rule import (
    ACCEPT,
    DIRECTIONS,
    FAIL,
    INCONCLUSIVE,
    OPS,
    PASS,
    REJECT,
    RULE,
    UNSURE,
    ClaimsError,
    ImprovementCall,
    decide,
    judge_gate,
    judge_improvement,
    runs_needed_text,
    threshold_of,
    verdict_text,
)

__all__ = ["ACCEPT", "DIRECTIONS", "EVIDENCE_CHECKS", "FAIL", "INCONCLUSIVE", "LENSES", "OPS", "PASS", "REJECT", "RULE",
           "UNSURE", "ClaimsError", "ImprovementCall", "decide", "evaluate_claim", "evaluate_claims", "judge_gate",
           "judge_improvement", "normalise_regime_value", "runs_needed_text", "threshold_of",
           "verdict_text"]
