"""The nightly with a history it cannot append to: one line with the way out, exit 1, the report
and the wiki still written, the database left as it was; a check-in outside the dated layout
has no history."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from history_synth import demo_template_for, write_checkin

from analysis.cli import main as cli_main
from analysis.contract.history import load_history
from analysis.contract.layout import history_db
from analysis.demo.nights import simulate_nights
from analysis.history.night import append
from analysis.history.store import HistoryError

PAGE = "# P\n\n<!-- evidence:begin id=p metrics=pe_median variants=incumbent,low_onset -->\n<!-- evidence:end -->\n"


def test_a_corrupt_history_does_not_stop_the_nightly(tmp_path: Path, capsys) -> None:
    nights = ["2026-04-01", "2026-04-02"]
    logs = simulate_nights(tmp_path / "in", nights, variants=["incumbent", "low_onset"], seeds=1, duration=4.0, rate=25.0)
    project = tmp_path / "p"
    (project / "wiki" / "assets").mkdir(parents=True)
    (project / "wiki" / "p.md").write_text(PAGE)
    common = ["--template", str(demo_template_for(["incumbent", "low_onset"], tmp_path / "template")),
              "--wiki", str(project / "wiki"), "--no-pdf", "--jobs", "1", "--project", str(project)]
    assert cli_main(["nightly", "--logs", str(logs[nights[0]]), "--date", nights[0], *common]) == 0
    db = history_db(project / "logs")
    db.write_bytes(b"\0garbage" * 64)
    capsys.readouterr()
    assert cli_main(["nightly", "--logs", str(logs[nights[1]]), "--date", nights[1], *common]) == 1
    captured = capsys.readouterr()
    (line,) = [x for x in captured.err.splitlines() if x.startswith("history:")]
    assert str(db) in line and "checkin history --rebuild" in line
    assert "nightly: the history could not be appended" in captured.err
    (folder,) = (project / "logs").glob("logs_Apr02_26/demo_inspection/run/checkin_*")
    assert load_history(folder) is None and next(folder.parent.glob("reports/run_*/report.tex")).is_file()
    assert "wiki-check: OK" in captured.out
    assert db.read_bytes() == b"\0garbage" * 64
    assert cli_main(["history", "--root", str(project / "logs"), "--rebuild"]) == 0
    capsys.readouterr()
    assert cli_main(["history", "--root", str(project / "logs"), "--json", "--no-figures"]) == 0
    assert json.loads(capsys.readouterr().out)["nights"] == nights


def test_a_checkin_outside_the_dated_layout_has_no_history(tmp_path: Path) -> None:
    folder = write_checkin(tmp_path / "logs", "2026-04-01", {"inc": [{"a": 1.0}]})
    moved = tmp_path / "elsewhere" / "ck"
    moved.parent.mkdir()
    folder.rename(moved)
    with pytest.raises(HistoryError, match="not in the dated layout"):
        append(moved)
