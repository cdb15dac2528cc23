"""Adjudication: each lens and verdict, the regime rule, the bootstrap CI, the ledgers."""
from __future__ import annotations

import json
import os
import random
import statistics
from pathlib import Path

import pytest

from analysis import cli
from analysis.contract.folder import load_checkin
from analysis.fsutil import OutputError
from analysis.report import claims as claims_mod
from analysis.report.claims import ACCEPT, INCONCLUSIVE, REJECT, adjudicate, evaluate

from .conftest import BASE_VARIANTS


def _by_id(verdicts):
    return {v.claim_id: v for v in verdicts}


def test_low_onset_rejected_on_gates_though_tracking_improves(checkin_dir: Path) -> None:
    v = _by_id(evaluate(load_checkin(checkin_dir)))["low_onset_beats_incumbent"]
    assert v.verdict == REJECT
    perf = {i.metric: i for i in v.improvements}
    # the tracking win is real: 0.178 -> 0.107 and 0.156 -> 0.074
    assert perf["pe_p99"].status == "improved" and perf["pe_p99"].improvement == pytest.approx(0.178 - 0.107)
    assert perf["pe_median"].improvement == pytest.approx(0.156 - 0.074)
    assert v.lens("performance").status == "pass"
    failed = {g.metric for g in v.gates if g.passed is False}
    assert failed == {"s_min_J_frac_below", "coverage", "reach_p99", "z_b_p99"}
    z = next(g for g in v.gates if g.metric == "z_b_p99")
    assert z.threshold == pytest.approx(1.5 * 0.0102) and z.value == pytest.approx(0.0311)
    assert v.lens("safety").status == "fail"
    assert all(m in " ".join(v.reasons) for m in failed)
    assert any("collapse together" in r for r in v.reasons)


def test_accept_when_everything_holds(checkin_dir: Path) -> None:
    v = _by_id(evaluate(load_checkin(checkin_dir)))["gentle_gain"]
    assert v.verdict == ACCEPT
    assert [lens.status for lens in v.lenses] == ["pass"] * 4


def test_ci_straddling_zero_is_inconclusive_and_reproducible(checkin_dir: Path) -> None:
    checkin = load_checkin(checkin_dir)
    v = _by_id(evaluate(checkin))["damping_helps"]
    assert v.verdict == INCONCLUSIVE
    imp = v.improvements[0]
    assert imp.status == "uncertain" and v.lens("evidence").status == "inconclusive"
    lo, hi = imp.ci
    assert lo < 0 < hi
    # an independent percentile bootstrap (stdlib random) agrees within Monte Carlo error
    seeds = [s["pe_p99"] for s in BASE_VARIANTS["damping_seeds"]["seeds"]]
    rnd = random.Random(7)
    boots = sorted(0.178 - statistics.fmean(rnd.choices(seeds, k=5)) for _ in range(20000))
    assert lo == pytest.approx(boots[int(0.025 * 20000)], abs=1.5e-3)
    assert hi == pytest.approx(boots[int(0.975 * 20000)], abs=1.5e-3)
    assert imp.improvement == pytest.approx(0.178 - statistics.fmean(seeds))
    again = _by_id(evaluate(checkin))["damping_helps"].improvements[0]
    assert again.ci == imp.ci


def test_seeds_clearly_better_accept(make_checkin) -> None:
    variants = {k: BASE_VARIANTS[k] for k in ("incumbent",)}
    variants["damping_seeds"] = {**BASE_VARIANTS["damping_seeds"], "seeds": [
        {**s, "pe_p99": s["pe_p99"] - 0.05} for s in BASE_VARIANTS["damping_seeds"]["seeds"]]}
    claims = claims_mod_yaml("damping_helps")
    v = evaluate(load_checkin(make_checkin(variants=variants, claims=claims)))[0]
    assert v.verdict == ACCEPT
    assert v.improvements[0].ci[0] > 0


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
    variants = {k: BASE_VARIANTS[k] for k in ("incumbent", "gentle")}
    variants["gentle"] = {**variants["gentle"], "seeds": [{**variants["gentle"]["seeds"][0], "pe_p99": 0.19}]}
    v = _by_id(evaluate(load_checkin(make_checkin(variants=variants, claims=claims_mod_yaml("gentle_gain")))))["gentle_gain"]
    assert v.verdict == REJECT and v.lens("performance").status == "fail"
    assert v.lens("safety").status == "pass"


@pytest.mark.parametrize("damage", ["damaged", "few_samples", "witness_flagged", "null_value"])
def test_weak_evidence_is_inconclusive(make_checkin, damage: str) -> None:
    def edit(runs, metrics):
        gentle = next(r for r in runs if r["variant"] == "gentle")
        if damage == "damaged":
            gentle["status"], gentle["reasons"] = "damaged", ["truncated chunk at offset 4096"]
            # the other lens inputs stay fine: a second, ok run keeps the numbers
            runs.append({**gentle, "run": "gentle_s1", "status": "ok", "reasons": []})
            metrics.extend({**m, "run": "gentle_s1"} for m in list(metrics) if m["run"] == "gentle_s0")
        elif damage == "few_samples":
            for m in metrics:
                if m["run"] == "gentle_s0" and m["metric"] == "coverage":
                    m["n"] = 120
        elif damage == "witness_flagged":
            gentle["witness_check"] = {**gentle["witness_check"], "flagged": ["s_min_J (max deviation 0.01 > 1e-06)"],
                                       "max_dev": {"s_min_J": 0.01, "s_min_G": 3e-9}}
        else:
            runs.append({**gentle, "run": "gentle_s1"})
            metrics.extend({**m, "run": "gentle_s1", "value": None, "status": "window empty"}
                           for m in list(metrics) if m["run"] == "gentle_s0")

    v = _by_id(evaluate(load_checkin(make_checkin(edit=edit))))["gentle_gain"]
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
    assert [(v.claim_id, v.verdict) for v in verdicts] == [("gentle_gain", ACCEPT)]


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
