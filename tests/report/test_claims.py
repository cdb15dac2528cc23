"""Adjudication through a check-in folder: each lens and verdict, the regime rule, the ledgers.
(The rule over plain numbers: tests/adjudication; the intervals: tests/inference.)"""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from analysis import cli
from analysis.adjudication import runs_needed_text
from analysis.contract.folder import load_checkin
from analysis.fsutil import OutputError
from analysis.report import claims as claims_mod
from analysis.report.claims import ACCEPT, INCONCLUSIVE, REJECT, adjudicate, evaluate

from .conftest import BASE_VARIANTS, SEED_OFFSETS, seeded


def _by_id(verdicts):
    return {v.claim_id: v for v in verdicts}


def test_low_onset_rejected_on_gates_though_tracking_improves(checkin_dir: Path) -> None:
    v = _by_id(evaluate(load_checkin(checkin_dir)))["low_onset_beats_incumbent"]
    assert v.verdict == REJECT
    perf = {i.metric: i for i in v.improvements}
    # the tracking win is there in the numbers (0.178 -> 0.107 and 0.156 -> 0.074), but on one
    # run each its spread is unknown: not an improvement the rule can count
    assert perf["pe_p99"].improvement == pytest.approx(0.178 - 0.107)
    assert perf["pe_median"].improvement == pytest.approx(0.156 - 0.074)
    assert {i.status for i in v.improvements} == {"too_few_runs"} and perf["pe_p99"].ci is None
    assert "one run each, so no interval" in perf["pe_p99"].reason
    assert v.lens("performance").status == "inconclusive"
    failed = {g.metric for g in v.gates if g.passed is False}
    assert failed == {"s_min_J_frac_below", "coverage", "reach_p99", "z_b_p99"}
    z = next(g for g in v.gates if g.metric == "z_b_p99")
    assert z.threshold == pytest.approx(1.5 * 0.0102) and z.value == pytest.approx(0.0311)
    assert v.lens("safety").status == "fail"
    assert all(m in " ".join(v.reasons) for m in failed)
    assert any("collapse together" in r for r in v.reasons)


def _seeded(*names: str, **kw) -> dict:
    return {n: seeded(n, **kw) for n in names}


def test_accept_when_everything_holds(make_checkin) -> None:
    """Five seeds each, the same seed values: a paired 15 % improvement far above min_effect."""
    folder = make_checkin(variants=_seeded("incumbent", "gentle"), claims=claims_mod_yaml("gentle_gain"))
    (v,) = evaluate(load_checkin(folder))
    assert v.verdict == ACCEPT, v.reasons
    assert [lens.status for lens in v.lenses] == ["pass"] * 4
    (imp,) = v.improvements
    assert imp.method == "paired t" and imp.paired and (imp.n_candidate, imp.n_incumbent) == (5, 5)
    assert imp.min_effect == pytest.approx(0.05 * 0.178) and imp.min_effect_text == "5%"
    assert imp.ci[0] > imp.min_effect and v.runs_needed is None and v.min_runs == 3


def test_one_run_each_is_never_accepted(checkin_dir: Path) -> None:
    """The same claim on one run each (gentle improves pe_p99 by 16 %): INCONCLUSIVE."""
    v = _by_id(evaluate(load_checkin(checkin_dir)))["gentle_gain"]
    assert v.verdict == INCONCLUSIVE
    assert "one run each: the run-to-run spread is unknown (min_runs 3 per side)" in v.reasons
    assert v.improvements[0].status == "too_few_runs" and v.runs_needed is None
    assert runs_needed_text(v) == "fly at least 3 runs per side to decide it"


def test_seeds_scattered_around_the_incumbent_are_inconclusive_with_runs_needed(make_checkin) -> None:
    """damping_seeds' pe_p99 scatters around the incumbent's (0.170 ... 0.186 against 0.178):
    the paired interval contains min_effect; it says how many seeds would likely decide."""
    from scipy import stats

    incumbent = seeded("incumbent", offsets=(0.0,) * 5)
    folder = make_checkin(variants={"incumbent": incumbent, "damping_seeds": BASE_VARIANTS["damping_seeds"]},
                          claims=claims_mod_yaml("damping_helps"))
    v = evaluate(load_checkin(folder))[0]
    imp = v.improvements[0]
    assert v.verdict == INCONCLUSIVE and imp.status == "uncertain"
    seeds = [s["pe_p99"] for s in BASE_VARIANTS["damping_seeds"]["seeds"]]
    low, high = stats.ttest_rel([0.178] * 5, seeds).confidence_interval(0.95)  # incumbent - candidate: lower is better
    assert imp.ci == pytest.approx((low, high), rel=1e-9)
    assert low < imp.min_effect < high and imp.method == "paired t"
    assert imp.runs_needed is not None and imp.runs_needed > 5 and v.runs_needed == imp.runs_needed
    assert f"about {imp.runs_needed} runs per side would likely decide it" in imp.reason


def test_seeds_clearly_better_accept(make_checkin) -> None:
    variants = {"incumbent": seeded("incumbent"), "damping_seeds": {**BASE_VARIANTS["damping_seeds"], "seeds": [
        {**s, "pe_p99": s["pe_p99"] - 0.05} for s in BASE_VARIANTS["damping_seeds"]["seeds"]]}}
    v = evaluate(load_checkin(make_checkin(variants=variants, claims=claims_mod_yaml("damping_helps"))))[0]
    assert v.verdict == ACCEPT
    assert v.improvements[0].ci[0] > v.improvements[0].min_effect


def claims_mod_yaml(claim_id: str) -> str:
    from .conftest import CLAIMS_YAML

    blocks = CLAIMS_YAML.split("  - id: ")
    keep = [b for b in blocks[1:] if b.startswith(claim_id + "\n")]
    return "claims:\n  - id: " + keep[0]


def test_regime_proxy_never_accepted(checkin_dir: Path) -> None:
    v = _by_id(evaluate(load_checkin(checkin_dir)))["low_onset_off_proxy"]
    # on the targeting-OFF proxy the change looks great (0.597 -> 0.027 below floor), yet:
    assert v.verdict == INCONCLUSIVE
    assert v.lens("regime").status == "inconclusive"
    assert "proxy" in " ".join(v.lens("regime").reasons)
    assert [lens.status for lens in v.lenses] == ["inconclusive"] * 4
    assert v.candidate_runs == ()


def test_only_runs_in_the_claimed_regime_count(make_checkin) -> None:
    def add_off_run(runs, metrics):  # a targeting-OFF run of low_onset with excellent numbers
        run = {**next(r for r in runs if r["variant"] == "low_onset"), "run": "low_onset_off_s9", "regime": {"targeting": "off"}}
        runs.append(run)
        for m in [m for m in metrics if m["run"] == "low_onset_s0"]:
            good = {"s_min_J_frac_below": 0.0, "coverage": 1.0, "reach_p99": 0.3, "z_b_p99": 0.001}
            metrics.append({**m, "run": "low_onset_off_s9", "regime": {"targeting": "off"}, "value": good.get(m["metric"], m["value"])})

    v = _by_id(evaluate(load_checkin(make_checkin(edit=add_off_run))))["low_onset_beats_incumbent"]
    assert v.verdict == REJECT and v.candidate_runs == ("low_onset_s0",)
    assert next(g for g in v.gates if g.metric == "coverage").value == pytest.approx(0.962)


def test_absent_improvement_rejects(make_checkin) -> None:
    """gentle is worse than the incumbent on every seed (0.19 against 0.178): REJECT."""
    gentle = seeded("gentle")
    gentle["seeds"] = [{**s, "pe_p99": 0.19 * (1 + o)} for s, o in zip(gentle["seeds"], SEED_OFFSETS, strict=True)]
    folder = make_checkin(variants={"incumbent": seeded("incumbent"), "gentle": gentle}, claims=claims_mod_yaml("gentle_gain"))
    v = _by_id(evaluate(load_checkin(folder)))["gentle_gain"]
    assert v.verdict == REJECT and v.lens("performance").status == "fail"
    assert v.lens("safety").status == "pass" and v.improvements[0].status == "absent"
    assert "lies below min_effect 5%" in v.reasons[0]


@pytest.mark.parametrize("damage", ["damaged", "few_samples", "witness_flagged", "null_value"])
def test_weak_evidence_is_inconclusive(make_checkin, damage: str) -> None:
    """A claim that five seeds each would ACCEPT, with one weakness each."""
    def edit(runs, metrics):
        gentle = next(r for r in runs if r["variant"] == "gentle")
        if damage == "damaged":
            gentle["status"], gentle["reasons"] = "damaged", ["truncated chunk at offset 4096"]
        elif damage == "few_samples":
            for m in metrics:
                if m["run"] == "gentle_s0" and m["metric"] == "coverage":
                    m["n"] = 120
        elif damage == "witness_flagged":
            gentle["witness_check"] = {**gentle["witness_check"], "flagged": ["s_min_J (max deviation 0.01 > 1e-06)"],
                                       "max_dev": {"s_min_J": 0.01, "s_min_G": 3e-9}}
        else:
            runs.append({**gentle, "run": "gentle_s9", "seed": 9})
            metrics.extend({**m, "run": "gentle_s9", "seed": 9, "value": None, "status": "window empty"}
                           for m in list(metrics) if m["run"] == "gentle_s0")

    variants = _seeded("incumbent", "gentle")
    assert evaluate(load_checkin(make_checkin(variants=variants, claims=claims_mod_yaml("gentle_gain"),
                                              checkin_id="checkin_PM0131")))[0].verdict == ACCEPT
    v = evaluate(load_checkin(make_checkin(variants=variants, claims=claims_mod_yaml("gentle_gain"), edit=edit)))[0]
    assert v.verdict == INCONCLUSIVE, v.reasons
    assert v.lens("evidence").status == "inconclusive"
    assert v.lens("safety").status == "pass"


def test_ledgers_append_only_and_verdicts_json(checkin_dir: Path) -> None:
    day = checkin_dir.parents[2]
    first = adjudicate(checkin_dir)
    md1 = (day / "CLAIMS.md").read_bytes()
    adjudicate(checkin_dir)
    md2 = (day / "CLAIMS.md").read_bytes()
    assert md2.startswith(md1) and len(md2) > len(md1)
    assert md2.count(b"`low_onset_beats_incumbent`: **REJECT**") == 2
    assert md2.count(b"# Claims ledger") == 1 and b"Decision rule" in md2
    lines = (day / "claims.jsonl").read_text().splitlines()
    assert len(lines) == 2 * len(first)
    assert [json.loads(x)["verdict"] for x in lines[:4]] == [v.verdict for v in first]
    doc = json.loads((checkin_dir / "verdicts.json").read_text())
    assert [v["claim_id"] for v in doc["verdicts"]] == [v.claim_id for v in first]


def test_crash_mid_write_keeps_the_old_ledger(checkin_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    day = checkin_dir.parents[2]
    adjudicate(checkin_dir)
    before = (day / "CLAIMS.md").read_bytes()

    def boom(src, dst):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OutputError):
        adjudicate(checkin_dir)
    monkeypatch.undo()
    assert (day / "CLAIMS.md").read_bytes() == before
    assert not [p for p in day.iterdir() if p.name.endswith(".tmp")]


def test_cli_exit_codes(checkin_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["adjudicate", str(checkin_dir)]) == 0
    assert cli.main(["adjudicate", str(checkin_dir), "--fail-on-reject"]) == 1
    out = capsys.readouterr().out
    assert "low_onset_beats_incumbent: REJECT" in out
    assert cli.main(["adjudicate", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]


def test_claims_file_overrides_template(checkin_dir: Path, tmp_path: Path) -> None:
    f = tmp_path / "claims.yaml"
    f.write_text(claims_mod_yaml("gentle_gain"))
    verdicts = adjudicate(checkin_dir, claims_file=f)
    assert [(v.claim_id, v.verdict) for v in verdicts] == [("gentle_gain", INCONCLUSIVE)]  # one run each


def test_bad_claims_file_is_one_clear_error(checkin_dir: Path, tmp_path: Path, capsys) -> None:
    f = tmp_path / "claims.yaml"
    f.write_text("claims:\n  - id: x\n    candidate: gentle\n    regime: {targeting: on}\n    gates:\n      - {metric: coverage, op: '=>', value: 1}\n")
    assert cli.main(["adjudicate", str(checkin_dir), "--claims", str(f)]) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "=>" in err and "Traceback" not in err


def test_decide_rule_order() -> None:
    L = claims_mod.Lens
    assert claims_mod.decide([L("a", "fail", ("x",)), L("b", "inconclusive", ("y",))]) == (REJECT, ("x",))
    assert claims_mod.decide([L("a", "pass", ("x",)), L("b", "inconclusive", ("y",))]) == (INCONCLUSIVE, ("y",))
    assert claims_mod.decide([L("a", "pass", ("x",))])[0] == ACCEPT


def test_template_naming_a_claims_file_uses_the_checkins_copy(make_checkin) -> None:
    from .conftest import CLAIMS_YAML

    folder = make_checkin(claims="claims_file: ../claims/nightly.yaml\n")
    (folder / "claims.yaml").write_text(CLAIMS_YAML)
    verdicts = _by_id(adjudicate(folder))
    assert verdicts["low_onset_beats_incumbent"].verdict == REJECT and len(verdicts) == 4


def test_two_concurrent_adjudications_lose_no_entry(checkin_dir: Path) -> None:
    import subprocess
    import sys

    code = "import sys; from pathlib import Path; from analysis.report.claims import adjudicate; adjudicate(Path(sys.argv[1]))"
    procs = [subprocess.Popen([sys.executable, "-c", code, str(checkin_dir)]) for _ in range(2)]
    assert [p.wait(timeout=60) for p in procs] == [0, 0]
    day = checkin_dir.parents[2]
    md = (day / "CLAIMS.md").read_text()
    assert md.count("`low_onset_beats_incumbent`: **REJECT**") == 2 and md.count("# Claims ledger") == 1
    assert len((day / "claims.jsonl").read_text().splitlines()) == 8


def test_sigkill_mid_adjudication_leaves_whole_ledgers(checkin_dir: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    day = checkin_dir.parents[2]
    prefix = ("# Claims ledger: earlier\n\n" + "old entry line\n" * 150_000).encode()  # ~2 MB to rewrite each time
    (day / "CLAIMS.md").write_bytes(prefix)
    code = ("import sys; from pathlib import Path; from analysis.report.claims import adjudicate\n"
            "adjudicate(Path(sys.argv[1])); print('go', flush=True)\n"
            "while True: adjudicate(Path(sys.argv[1]))")
    for delay in (0.013, 0.041):
        proc = subprocess.Popen([sys.executable, "-c", code, str(checkin_dir)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "go"
        time.sleep(delay)  # somewhere inside a later adjudication
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        md = (day / "CLAIMS.md").read_bytes()
        assert md.startswith(prefix)  # earlier bytes never rewritten
        tail = md[len(prefix):].decode()
        assert tail.endswith("`\n\n")  # the last entry is whole
        n_md = tail.count("- adjudicated by ")
        assert n_md == ("\n" + tail).count("\n## ") and n_md % 4 == 0 and n_md >= 4  # whole adjudications only
        lines = (day / "claims.jsonl").read_text().splitlines()
        assert all(json.loads(x)["claim_id"] for x in lines)  # every line whole
        # claims.jsonl (the journal) is renamed in first, then CLAIMS.md: a kill between the two
        # leaves the journal one adjudication ahead (the next adjudication writes the entry)
        assert len(lines) % 4 == 0 and 0 <= len(lines) - n_md <= 4
