"""Each rule of the verdict on small in-memory check-ins: min_runs, min_effect both ways,
paired against unpaired, the runs-needed estimate, one run each, every improvement must hold,
the worst run decides, the proxy view, bad input, and the contract's versions."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from memory_checkin import checkin
from scipy import stats

from analysis.adjudication import ACCEPT, INCONCLUSIVE, REJECT, ClaimsError, evaluate_claim, runs_needed_text
from analysis.contract.records import Adjudication, Verdict
from analysis.errors import CheckinError
from analysis.inference import decision_power
from analysis.schema.claims import ClaimScope, ClaimSpec, Evidence, Gate, Improve, MinEffect, parse_claims
from analysis.yamlio import parse_yaml

#: the same per-seed noise for every variant (common random numbers), and a small own part
COMMON = (0.04, -0.03, 0.01, 0.05, -0.02, 0.0, 0.03, -0.04, 0.02, -0.01)
OWN = (0.002, -0.001, 0.0015, -0.002, 0.0005, 0.001, -0.0015, 0.0, 0.002, -0.0005)


def flown(level: float, n: int, *, own_scale: float = 1.0, own_shift: int = 3, seeds: list[object] | None = None,
          targeting: str = "on", metric: str = "pe",
          extra: dict[str, float] | None = None) -> list[tuple[object, str, dict[str, float]]]:
    """``n`` runs of one variant: ``level * (1 + common_seed + own_seed)`` (``own_shift``: which
    own draws this variant gets; two variants with the same shift share them)."""
    seeds = list(range(n)) if seeds is None else seeds
    out = []
    for k, seed in enumerate(seeds):
        s = int(seed) % len(COMMON) if isinstance(seed, int) else k
        out.append((seed, targeting, {metric: level * (1 + COMMON[s] + own_scale * OWN[(s + own_shift) % len(OWN)]),
                                      **(extra or {})}))
    return out


def spec(*improves: Improve, gates: tuple[Gate, ...] = (), min_runs: int = 3, regime: str = "on") -> ClaimSpec:
    return ClaimSpec(id="c", candidate="cand", incumbent="inc", regime={"targeting": regime}, improves=improves,
                     gates=gates, evidence=Evidence(min_samples=100, min_runs=min_runs))


LOWER = Improve("pe", "lower")  # the default min_effect: 5 % of the incumbent's value


def test_min_runs_per_side(tmp_path: Path) -> None:
    """A 20 % improvement, clear on two seeds: not accepted below min_runs, accepted at it."""
    two = checkin({"cand": flown(0.8, 2), "inc": flown(1.0, 2)})
    v = evaluate_claim(two, spec(LOWER))
    assert v.verdict == INCONCLUSIVE and v.improvements[0].status == "too_few_runs"
    assert "cand has 2 usable runs in the claimed regime, fewer than min_runs 3" in v.reasons
    assert v.runs_needed == 3 and runs_needed_text(v) == "about 3 runs per side would likely decide it"
    assert evaluate_claim(two, spec(LOWER, min_runs=2)).verdict == ACCEPT
    assert evaluate_claim(checkin({"cand": flown(0.8, 3), "inc": flown(1.0, 3)}), spec(LOWER)).verdict == ACCEPT


def _low_coverage(c, run: str, metric: str = "pe"):
    """``c`` with ``run``'s record of ``metric`` at coverage 0.6 (< min_coverage 0.95): the
    Headline leaves its value out."""
    import dataclasses

    metrics = tuple(dataclasses.replace(m, coverage=0.6, min_coverage=0.95) if (m.run, m.metric) == (run, metric)
                    else dataclasses.replace(m, coverage=1.0, min_coverage=0.95) for m in c.metrics)
    return dataclasses.replace(c, metrics=metrics)


def test_min_runs_counts_the_runs_the_values_rest_on() -> None:
    """A run whose record is low-coverage is left out of the Headline's values, so it is not a
    usable run of the claim: the reason's counts, the interval's n, the gates, the runs needed
    and the accept text all rest on the same runs. (Before: "cand has 2 usable runs" counted it
    while the interval rested on 1, and with 3 runs no count was short at all.)"""
    two = _low_coverage(checkin({"cand": flown(0.8, 2, extra={"z": 1.0}), "inc": flown(1.0, 3, extra={"z": 1.0})}),
                        "cand-1")
    v = evaluate_claim(two, spec(LOWER, gates=(Gate("z", "<=", value=2.0, relative=None),)))
    imp = v.improvements[0]
    assert v.verdict == INCONCLUSIVE and imp.n_candidate == 1 and imp.n_incumbent == 3
    assert "cand has 1 usable run in the claimed regime (1 more left out of its values: low coverage), " \
           "fewer than min_runs 3" in v.reasons, v.reasons
    assert not any("2 usable runs" in r for r in v.reasons)
    # a gate rests on every run with a usable value of its own metric: cand-1's z is measured
    assert v.gates[0].reason.endswith("(worst of 2 runs)"), v.gates[0].reason
    three = _low_coverage(checkin({"cand": flown(0.8, 3), "inc": flown(1.0, 3)}), "cand-2")
    v = evaluate_claim(three, spec(LOWER))
    imp = v.improvements[0]
    assert imp.n_candidate == 2 and imp.status == "too_few_runs"
    assert "cand has 2 usable runs in the claimed regime (1 more left out of its values: low coverage), " \
           "fewer than min_runs 3" in v.reasons, v.reasons
    assert v.runs_needed == 3
    regime = next(lens for lens in v.lenses if lens.name == "regime")
    assert regime.reasons == ("judged with targeting=on: 2 cand run(s), 3 inc run(s)",)
    # the same runs without the weak record: an ACCEPT on 3 vs 3 (nothing else differs)
    assert evaluate_claim(checkin({"cand": flown(0.8, 3), "inc": flown(1.0, 3)}), spec(LOWER)).verdict == ACCEPT


def test_a_gate_broken_on_a_run_left_out_for_another_metric_rejects() -> None:
    """cand-1 breaks the safety gate z <= 2 (z = 5, its record whole) while its pe record is of
    low coverage: it is left out of the improvement's values, not of the gate's. The gate fails
    on it and the claim is a REJECT naming the bound (it read INCONCLUSIVE on a low-coverage
    reason, the broken bound never said, when the gate rested on the runs of every metric)."""
    runs = {"cand": flown(0.8, 4, extra={"z": 1.0}), "inc": flown(1.0, 4, extra={"z": 1.0})}
    seed, targeting, values = runs["cand"][1]
    runs["cand"][1] = (seed, targeting, {**values, "z": 5.0})
    c = _low_coverage(checkin(runs), "cand-1")
    v = evaluate_claim(c, spec(LOWER, gates=(Gate("z", "<=", value=2.0, relative=None),)))
    g = v.gates[0]
    assert v.verdict == REJECT and g.passed is False and g.value == 5.0, v.reasons
    assert "gate z <= 2 FAILS: 5 (worst of 4 runs)" in v.reasons, v.reasons
    assert v.improvements[0].n_candidate == 3  # the improvement still rests on the runs of every metric
    # a relative gate's incumbent mean is that metric's headline over the incumbent's runs
    rel = evaluate_claim(c, spec(LOWER, gates=(Gate("z", "<=", value=None, relative=1.5),)))
    assert rel.gates[0].incumbent == pytest.approx(1.0) and rel.verdict == REJECT


def test_one_run_each_never_accepts() -> None:
    one = checkin({"cand": flown(0.5, 1), "inc": flown(1.0, 1)})
    for min_runs in (1, 3):
        v = evaluate_claim(one, spec(LOWER, min_runs=min_runs))
        assert v.verdict == INCONCLUSIVE and v.improvements[0].ci is None
        assert "one run each, so no interval" in v.improvements[0].reason
        assert "one run each: the run-to-run spread is unknown (min_runs 3 per side)" in v.reasons or min_runs == 1


def test_min_effect_both_ways() -> None:
    """A 3 % improvement, tight on five seeds: below the default 5 % it is absent (REJECT);
    held to 2 % (relative or absolute) it is there (ACCEPT)."""
    c = checkin({"cand": flown(0.97, 5), "inc": flown(1.0, 5)})
    v = evaluate_claim(c, spec(LOWER))
    imp = v.improvements[0]
    assert v.verdict == REJECT and imp.status == "absent" and imp.ci[1] < imp.min_effect
    assert imp.min_effect == pytest.approx(0.05 * np.mean([r[2]["pe"] for r in flown(1.0, 5)]))
    assert "lies below min_effect 5%" in v.reasons[0]
    for effect in (MinEffect(0.02, True, "2%"), MinEffect(0.02, False, "0.02")):
        v = evaluate_claim(c, spec(Improve("pe", "lower", effect)))
        assert v.verdict == ACCEPT and v.improvements[0].min_effect_text == effect.text
    # min_effect 0 (the old rule) accepts a 0.3 % change; the default does not
    tiny = checkin({"cand": flown(0.997, 5), "inc": flown(1.0, 5)})
    assert evaluate_claim(tiny, spec(Improve("pe", "lower", MinEffect(0.0, False, "0")))).verdict == ACCEPT
    assert evaluate_claim(tiny, spec(LOWER)).verdict == REJECT


def test_an_interval_containing_min_effect_is_inconclusive_and_says_which() -> None:
    noisy = checkin({"cand": flown(0.95, 4, own_scale=20, own_shift=7), "inc": flown(1.0, 4, own_scale=20)})
    v = evaluate_claim(noisy, spec(LOWER))
    imp = v.improvements[0]
    assert v.verdict == INCONCLUSIVE and imp.status == "uncertain"
    assert imp.ci[0] < imp.min_effect < imp.ci[1] and "contains min_effect 5%" in imp.reason


def test_paired_by_seed_against_unpaired() -> None:
    """The same numbers: paired by seed, the common noise cancels and the 8 % improvement is
    clear; flown on different seeds, Welch's interval holds that noise and cannot decide."""
    cand, inc = flown(0.92, 5), flown(1.0, 5)
    paired = evaluate_claim(checkin({"cand": cand, "inc": inc}), spec(LOWER))
    p = paired.improvements[0]
    a, b = [r[2]["pe"] for r in cand], [r[2]["pe"] for r in inc]
    ref = stats.ttest_rel(b, a).confidence_interval(0.95)  # incumbent - candidate: lower is better
    assert paired.verdict == ACCEPT and p.method == "paired t" and p.paired is True
    assert p.ci == pytest.approx((ref.low, ref.high)) and p.pairing == "paired by seed (5 seeds)"
    other = [(seed + 100, t, v) for seed, t, v in cand]  # the candidate's runs under other seed numbers
    unpaired = evaluate_claim(checkin({"cand": other, "inc": inc}), spec(LOWER))
    u = unpaired.improvements[0]
    ref = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    assert u.method == "Welch t" and u.paired is False and u.ci == pytest.approx((ref.low, ref.high))
    assert "different seeds (0 shared; 5 and 5 runs)" in u.pairing and unpaired.verdict == INCONCLUSIVE
    assert "Welch t, 5 vs 5 runs" in u.reason


def test_no_shared_seeds_and_no_seeds_are_unpaired_never_an_error() -> None:
    v = evaluate_claim(checkin({"cand": flown(0.8, 4, seeds=[None] * 4), "inc": flown(1.0, 3)}), spec(LOWER))
    assert v.improvements[0].method == "Welch t" and "a run has no seed value" in v.improvements[0].pairing
    assert v.verdict in (ACCEPT, INCONCLUSIVE)


def test_runs_needed_would_likely_decide() -> None:
    """The estimate: at the observed paired spread and improvement, the fewest seeds with an 80 %
    chance to decide (scipy's noncentral t), and flying that many decides about that often."""
    c = checkin({"cand": flown(0.93, 4, own_scale=8, own_shift=7), "inc": flown(1.0, 4, own_scale=8)})
    v = evaluate_claim(c, spec(LOWER))
    imp = v.improvements[0]
    assert v.verdict == INCONCLUSIVE and imp.status == "uncertain"
    n = imp.runs_needed
    assert n is not None and n > 4 and v.runs_needed == n
    sd = imp.ci and (imp.ci[1] - imp.ci[0]) / 2 / stats.t.ppf(0.975, 3) * math.sqrt(4)  # the paired sd back
    d = imp.improvement
    power = [float(stats.nct.sf(stats.t.ppf(0.975, k - 1), k - 1, (d - imp.min_effect) * math.sqrt(k) / sd)) for k in (n - 1, n)]
    assert power[0] < 0.8 <= power[1]
    assert float(decision_power(d, imp.min_effect, (sd,), n, paired=True)) == pytest.approx(power[1])
    # fly n seeds of those numbers (normal at the observed mean and spread): it decides ~80 %
    rng = np.random.default_rng(0)
    diffs = rng.normal(d, sd, (4000, n))
    low = diffs.mean(1) - stats.t.ppf(0.975, n - 1) * diffs.std(1, ddof=1) / math.sqrt(n)
    assert float(np.mean(low > imp.min_effect)) == pytest.approx(0.8, abs=0.05)
    assert f"about {n} runs per side would likely decide it" in imp.reason


def test_every_claimed_improvement_must_hold() -> None:
    both = {"cand": flown(0.8, 5, metric="pe", extra=None), "inc": flown(1.0, 5)}
    for runs, level in ((both["cand"], 0.8), (both["inc"], 1.0)):
        for k, (_, _, values) in enumerate(runs):
            values["oe"] = level * (1 + 20 * OWN[k]) if level == 1.0 else 0.96 * (1 - 20 * OWN[k])
    c = checkin(both)
    v = evaluate_claim(c, spec(LOWER, Improve("oe", "lower")))
    statuses = [i.status for i in v.improvements]
    assert statuses[0] == "improved" and statuses[1] == "uncertain" and v.verdict == INCONCLUSIVE
    for _, _, values in both["cand"]:
        values["oe"] = 1.2
    v = evaluate_claim(checkin(both), spec(LOWER, Improve("oe", "lower")))
    assert [i.status for i in v.improvements] == ["improved", "absent"] and v.verdict == REJECT


def test_the_worst_run_decides_a_gate_even_on_one_run() -> None:
    gate = Gate("s_min", ">=", 0.01, None)
    one = checkin({"cand": flown(0.5, 1, extra={"s_min": 0.002}), "inc": flown(1.0, 1, extra={"s_min": 0.03})})
    assert evaluate_claim(one, spec(LOWER, gates=(gate,))).verdict == REJECT
    runs = flown(0.8, 5, extra={"s_min": 0.03})
    runs[3][2]["s_min"] = 0.009  # one seed of five dips below the gate
    v = evaluate_claim(checkin({"cand": runs, "inc": flown(1.0, 5, extra={"s_min": 0.03})}), spec(LOWER, gates=(gate,)))
    assert v.verdict == REJECT and v.gates[0].value == 0.009 and "worst of 5 runs" in v.gates[0].reason


def test_proxy_view_is_the_same_rule_on_the_other_regime_and_never_decides() -> None:
    runs = {"cand": flown(0.8, 5, targeting="off", extra={"s_min": 0.03}),
            "inc": flown(1.0, 5, targeting="off", extra={"s_min": 0.03})}
    gates = (Gate("s_min", ">=", 0.01, None),)
    c = checkin(runs)
    v = evaluate_claim(c, spec(LOWER, gates=gates, regime="on"))
    assert v.verdict == INCONCLUSIVE and v.proxy is not None
    assert v.proxy.regime == {"targeting": "off"} and len(v.proxy.candidate_runs) == 5
    assert "never judged on a proxy" in v.proxy.not_used
    direct = evaluate_claim(c, spec(LOWER, gates=gates, regime="off"))  # the same claim made for OFF
    assert direct.verdict == ACCEPT
    assert v.proxy.lenses == (direct.lens("performance"), direct.lens("safety"))
    assert v.proxy.improvements == direct.improvements and v.proxy.gates == direct.gates
    # a claim judged in its own regime carries no proxy view
    assert direct.proxy is None


def test_a_percentage_of_an_incumbent_at_zero_names_file_line_and_key() -> None:
    text = "claims:\n  - id: c\n    candidate: cand\n    regime: {targeting: on}\n    improves:\n" \
           "      - {metric: pe, direction: lower, min_effect: 10%}\n"
    doc = parse_yaml(text, "claims.yaml")
    (claim,) = parse_claims(doc, ("claims",), doc.data["claims"], ClaimScope(("pe",), ("targeting",), "inc"))
    zero = checkin({"cand": flown(0.0, 3), "inc": [(k, "on", {"pe": 0.0}) for k in range(3)]})
    with pytest.raises(ClaimsError) as err:
        evaluate_claim(zero, claim)
    msg = str(err.value)
    assert msg.startswith("claims.yaml:6: claims[0].improves[0].min_effect: min_effect 10% is a percentage") and "\n" not in msg
    default = parse_claims(doc, ("claims",), [{**doc.data["claims"][0], "improves": [{"metric": "pe", "direction": "lower"}]}],
                           ClaimScope(("pe",), ("targeting",), "inc"))[0]
    with pytest.raises(ClaimsError, match=r"claims\.yaml:\d+: claims\[0\]\.improves\[0\] \(the default min_effect\): min_effect 5%"):
        evaluate_claim(zero, default)


@pytest.mark.parametrize("evidence,message", [
    ("{min_runs: 0}", "evidence.min_runs: must be >= 1, got 0"),
    ("{min_effect: -0.1}", "evidence.min_effect: expected a number >= 0"),
    ("{min_effect: -5%}", "evidence.min_effect: expected a number >= 0"),
    ("{min_effect: five}", "evidence.min_effect: expected a number >= 0"),
    ("{min_effect: true}", "evidence.min_effect: expected a number >= 0"),
    ("{min_effect: .inf}", "evidence.min_effect: expected a number >= 0"),
    ("{bootstrap: 2000}", "evidence.bootstrap: is no longer used"),
])
def test_bad_evidence_is_one_line_naming_file_line_and_key(evidence: str, message: str) -> None:
    text = f"claims:\n  - id: c\n    candidate: cand\n    regime: {{targeting: on}}\n    improves:\n" \
           f"      - {{metric: pe, direction: lower}}\n    evidence: {evidence}\n"
    doc = parse_yaml(text, "t.yaml")
    with pytest.raises(CheckinError) as err:
        parse_claims(doc, ("claims",), doc.data["claims"], ClaimScope(("pe",), ("targeting",), "inc"))
    assert str(err.value).startswith("t.yaml:7: claims[0].") and message in str(err.value), str(err.value)
    assert "\n" not in str(err.value)
    per_improvement = text.replace("direction: lower}", "direction: lower, min_effect: -3}").replace(f"    evidence: {evidence}\n", "")
    doc = parse_yaml(per_improvement, "t.yaml")
    with pytest.raises(CheckinError, match=r"^t\.yaml:6: claims\[0\]\.improves\[0\]\.min_effect: expected a number >= 0"):
        parse_claims(doc, ("claims",), doc.data["claims"], ClaimScope(("pe",), ("targeting",), "inc"))


def test_min_effect_forms_parse() -> None:
    text = "claims:\n  - id: c\n    candidate: cand\n    regime: {targeting: on}\n    improves:\n" \
           "      - {metric: pe, direction: lower, min_effect: 2.5 %}\n      - {metric: oe, direction: higher, min_effect: 0.002}\n" \
           "      - {metric: oe, direction: lower}\n    evidence: {min_runs: 4, min_effect: 1%}\n"
    doc = parse_yaml(text, "t.yaml")
    (claim,) = parse_claims(doc, ("claims",), doc.data["claims"], ClaimScope(("pe", "oe"), ("targeting",), "inc"))
    assert [(i.min_effect.value, i.min_effect.relative) for i in claim.improves] == [(0.025, True), (0.002, False), (0.01, True)]
    assert claim.evidence.min_runs == 4 and claim.improves[2].min_effect.at.startswith("t.yaml:9: claims[0].evidence.min_effect")


def test_verdicts_of_version_3_still_read_and_version_4_round_trips() -> None:
    c = checkin({"cand": flown(0.8, 5, targeting="off"), "inc": flown(1.0, 5, targeting="off")})
    v = evaluate_claim(c, spec(LOWER, regime="on"))
    assert Verdict.from_dict(json.loads(json.dumps(v.to_dict()))) == v
    old = v.to_dict()
    for key in ("min_runs", "runs_needed", "proxy"):
        del old[key]
    for imp in old["improvements"]:
        for key in ("method", "paired", "pairing", "n_candidate", "n_incumbent", "min_effect", "min_effect_text",
                    "confidence", "runs_needed"):
            del imp[key]
    back = Verdict.from_dict(old)
    assert back.proxy is None and back.runs_needed is None and back.improvements[0].method is None
    adj = Adjudication(id="a" * 32, time="t", checkin_id="checkin_PM0101", experiment="x", checkin="c", template_sha256="s",
                       tool_version="0", git_commit="g", rule="r", verdicts=(back,))
    assert adj.to_dict()["schema_version"] == 4
