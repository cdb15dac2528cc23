"""The decision rule against an independent oracle on random check-ins (no files): single runs,
and several seeds whose intervals the oracle takes from scipy.stats (ttest_rel, Welch's
ttest_ind), not from analysis.inference."""
from __future__ import annotations

import math
import operator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from memory_checkin import checkin
from scipy import stats

from analysis.adjudication import ClaimsError, evaluate_claim
from analysis.contract.folder import Checkin
from analysis.schema.claims import ClaimSpec, Evidence, Gate, Improve, MinEffect

OPS = {"<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}
value = st.floats(min_value=-10, max_value=10, allow_nan=False).map(lambda x: round(x, 3))


def _checkin(cand: list[dict[str, float]], inc: list[dict[str, float]], cand_targeting: str,
             cand_seeds: list[int] | None = None) -> Checkin:
    """One run per entry of ``cand`` and ``inc`` (seed = index unless given)."""
    seeds = cand_seeds or list(range(len(cand)))
    return checkin({"cand": [(s, cand_targeting, v) for s, v in zip(seeds, cand, strict=True)],
                    "inc": [(k, "on", v) for k, v in enumerate(inc)]}, unit="")


def _gates_fail(gs: list[Gate], cand: list[dict[str, float]], inc: list[dict[str, float]]) -> bool:
    for g in gs:
        bound = g.value if g.relative is None else g.relative * math.fsum(r[g.metric] for r in inc) / len(inc)
        if not all(OPS[g.op](r[g.metric], bound) for r in cand):  # every run: the worst decides
            return True
    return False


@settings(max_examples=150, deadline=None)
@given(
    improves=st.lists(st.tuples(st.sampled_from(["lower", "higher"]), value, value), min_size=0, max_size=3),
    gates=st.lists(st.tuples(st.sampled_from(list(OPS)), value, value, st.booleans(), st.floats(0.1, 3)), min_size=0, max_size=3),
    cand_targeting=st.sampled_from(["on", "on", "on", "off"]),
    min_runs=st.sampled_from([1, 3]),
)
def test_single_runs_match_oracle(improves, gates, cand_targeting, min_runs) -> None:
    cand, inc, imps, gs = {}, {}, [], []
    for i, (direction, c, n) in enumerate(improves):
        cand[f"m{i}"], inc[f"m{i}"] = c, n
        imps.append(Improve(metric=f"m{i}", direction=direction, min_effect=MinEffect(0.001, False, "0.001")))
    for j, (op, c, n, relative, factor) in enumerate(gates):
        cand[f"g{j}"], inc[f"g{j}"] = c, n
        gs.append(Gate(metric=f"g{j}", op=op, value=None if relative else n, relative=factor if relative else None))
    if not imps and not gs:
        return
    spec = ClaimSpec(id="p", candidate="cand", incumbent="inc", regime={"targeting": "on"}, improves=tuple(imps),
                     gates=tuple(gs), evidence=Evidence(min_samples=1000, confidence=0.95, min_runs=min_runs))
    verdict = evaluate_claim(_checkin([cand], [inc], cand_targeting), spec).verdict

    # the oracle: the rule as written in the issue, computed by hand
    if cand_targeting != "on":
        expected = "INCONCLUSIVE"  # judged only on a proxy: never ACCEPT, and no REJECT from proxy numbers
    elif _gates_fail(gs, [cand], [inc]):
        expected = "REJECT"  # the worst run decides, on one run as on many
    elif imps or min_runs > 1:
        expected = "INCONCLUSIVE"  # one run each: no spread, no interval; never ACCEPT
    else:
        expected = "ACCEPT"  # a gates-only claim that asks for one run
    assert verdict == expected


def _oracle_interval(c: list[float], i: list[float], paired: bool) -> tuple[float, float]:
    if paired:
        d = [a - b for a, b in zip(c, i, strict=True)]
        if max(d) == min(d):
            return d[0], d[0]
        return tuple(stats.ttest_rel(c, i).confidence_interval(0.95))
    if max(c) == min(c) and max(i) == min(i):
        return c[0] - i[0], c[0] - i[0]
    if max(c) == min(c) or max(i) == min(i):  # scipy's Welch df is nan here: one side's variance alone
        vary = i if max(c) == min(c) else c
        se = stats.tstd(vary) / math.sqrt(len(vary))
        q = stats.t.ppf(0.975, len(vary) - 1)
        est = sum(c) / len(c) - sum(i) / len(i)
        return est - q * se, est + q * se
    return tuple(stats.ttest_ind(c, i, equal_var=False).confidence_interval(0.95))


seed_values = st.lists(st.floats(min_value=-2, max_value=2, allow_nan=False).map(lambda x: round(x, 2)), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(2, 6),
    paired=st.booleans(),
    improves=st.lists(st.tuples(st.sampled_from(["lower", "higher"]), seed_values, seed_values, st.floats(0, 1.5),
                                st.booleans(), st.floats(0, 3), st.sampled_from([0.01, 0.1, 1.0])), min_size=1, max_size=3),
    gate=st.one_of(st.none(), st.tuples(st.sampled_from(list(OPS)), seed_values, st.floats(-2, 2))),
    min_runs=st.sampled_from([2, 3, 5]),
)
def test_seeded_claims_match_oracle(n, paired, improves, gate, min_runs) -> None:
    cand = [dict() for _ in range(n)]
    inc = [dict() for _ in range(n)]
    imps = []
    for j, (direction, noise, i, effect, relative, shift, scale) in enumerate(improves):
        me = MinEffect(effect / 10, True, f"{effect * 10:g}%") if relative else MinEffect(effect, False, f"{effect:g}")
        inc_mean = math.fsum(3.0 + x for x in i[:n]) / n
        m = me.value * abs(inc_mean) if relative else me.value
        better = -1.0 if direction == "lower" else 1.0
        for k in range(n):  # candidate = incumbent + (shift x min_effect + noise) in the better direction
            inc[k][f"m{j}"] = 3.0 + i[k]
            cand[k][f"m{j}"] = round(inc[k][f"m{j}"] + better * (shift * m + scale * noise[k]), 6)
        imps.append(Improve(metric=f"m{j}", direction=direction, min_effect=me))
    gs = []
    if gate is not None:
        op, gv, bound = gate
        for k in range(n):
            cand[k]["g"], inc[k]["g"] = gv[k], 0.0
        gs.append(Gate(metric="g", op=op, value=bound, relative=None))
    spec = ClaimSpec(id="s", candidate="cand", incumbent="inc", regime={"targeting": "on"}, improves=tuple(imps),
                     gates=tuple(gs), evidence=Evidence(min_samples=1000, confidence=0.95, min_runs=min_runs))
    cand_seeds = None if paired else [100 + k for k in range(n)]  # no seed shared: unpaired (Welch)
    checkin = _checkin(cand, inc, "on", cand_seeds)
    try:
        verdict = evaluate_claim(checkin, spec)
    except ClaimsError:  # a percentage of an incumbent that is 0 cannot happen: the incumbent is 3 +- 2
        pytest.fail("unexpected ClaimsError")

    statuses = []
    for imp in imps:
        sign = -1.0 if imp.direction == "lower" else 1.0
        c = [sign * r[imp.metric] for r in cand]
        i = [sign * r[imp.metric] for r in inc]
        inc_mean = math.fsum(r[imp.metric] for r in inc) / n
        m = imp.min_effect.value * abs(inc_mean) if imp.min_effect.relative else imp.min_effect.value
        low, high = _oracle_interval(c, i, paired)
        got = next(x for x in verdict.improvements if x.metric == imp.metric)
        assert got.ci == pytest.approx((low, high), rel=1e-7, abs=1e-9)
        assert got.paired is paired and got.min_effect == pytest.approx(m)
        if high < m:
            statuses.append("absent")
        elif low > m:
            statuses.append("improved" if n >= min_runs else "too_few_runs")
        else:
            statuses.append("uncertain")
    if any(math.isclose(b, imp_m, abs_tol=1e-9) for x in verdict.improvements for b in (x.ci or ()) for imp_m in (x.min_effect,)):
        return  # a bound on the margin: the oracle's float and ours may round either way
    assert [x.status for x in verdict.improvements] == statuses
    if _gates_fail(gs, cand, inc) or "absent" in statuses:
        expected = "REJECT"
    elif n < min_runs or any(s != "improved" for s in statuses):
        expected = "INCONCLUSIVE"
    else:
        expected = "ACCEPT"
    assert verdict.verdict == expected
