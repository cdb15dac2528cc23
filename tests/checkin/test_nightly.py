"""`checkin nightly` end to end: check-in, adjudication, report, placement, wiki-check."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from analysis.cli import main as cli_main
from analysis.provenance import REPO_ROOT


@pytest.fixture()
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder to run in (the template's outputs.root `logs` is relative to it) with a wiki copy."""
    shutil.copytree(REPO_ROOT / "wiki", tmp_path / "wiki", ignore=shutil.ignore_patterns("assets", "pickplace.md"))
    (tmp_path / "wiki" / "assets").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_nightly_decides_reports_and_places(workdir: Path, demo_logs: Path, capsys) -> None:
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(workdir / "wiki"),
                     "--jobs", "2"])
    out = capsys.readouterr().out
    assert code == 0, out
    day = workdir / "logs" / "logs_Dec14_26"
    (checkin,) = (day / "demo_inspection" / "run").glob("checkin_*")
    ledger = [json.loads(line) for line in (day / "claims.jsonl").read_text().splitlines()]
    verdicts = {e["verdict"]["claim_id"] if "claim_id" in e.get("verdict", {}) else e["claim_id"]: e for e in ledger}
    text = (day / "CLAIMS.md").read_text()
    assert "low_onset_beats_incumbent" in text and "REJECT" in text
    assert "REJECT       low_onset_beats_incumbent" in out
    assert "gate s_min_J_frac_below <= 0.05 FAILS" in out
    assert "INCONCLUSIVE low_onset_on_off_proxy" in out
    assert len(verdicts) == 3
    report = checkin.parent / "reports" / checkin.name.replace("checkin_", "run_")
    assert (report / "report.tex").exists()
    if shutil.which("latexmk"):
        assert (report / "report.pdf").read_bytes()[:5] == b"%PDF-"
    assert "wiki-check: OK" in out
    placed = (workdir / "wiki" / "onset_footgun.md").read_text()
    assert "evidence:provenance" in placed and checkin.name in placed
    # wiki-check on its own agrees right after the nightly run
    assert cli_main(["wiki-check", "--wiki", str(workdir / "wiki")]) == 0


def test_fail_on_reject_exits_nonzero_for_nightly_jobs(workdir: Path, demo_logs: Path, tmp_path: Path, capsys) -> None:
    logs = tmp_path / "four"
    logs.mkdir()
    for v in ("incumbent", "low_onset", "incumbent_off", "low_onset_off"):  # every variant a claim names
        shutil.copy(demo_logs / f"{v}.mcap", logs)
    code = cli_main(["nightly", "--logs", str(logs), "--wiki", str(workdir / "wiki"), "--no-pdf", "--fail-on-reject",
                     "--jobs", "1"])
    captured = capsys.readouterr()
    assert code == 1
    assert "a claim was REJECTed (--fail-on-reject)" in captured.err
