"""The night's history as the report and the wiki print it: every string from a log (parameter
names and values, variants) goes through the escaping of its format; numbers are the note's."""
from __future__ import annotations

from pathlib import Path

from history_synth import write_checkin

from analysis.contract.folder import load_checkin
from analysis.contract.history import Change, HistoryNote, MetricDelta, Step, history_document, load_history
from analysis.report.history_view import md_context, tex_context
from analysis.report.latex import write_report
from analysis.report.render import tex_escape

HOSTILE_KEY = "ctl.gain\\input{/etc/passwd}$%_#"
HOSTILE_VALUE = "}{\\end{document}"


def _note(checkin_id: str) -> HistoryNote:
    change = Change("parameter", HOSTILE_KEY, 0.5, HOSTILE_VALUE)
    step = Step(variant="inc_1", metric="m_a", unit="m", night="2026-06-05", checkin_id=checkin_id,
                previous_night="2026-06-04", before=2.0, after=3.0, nights_before=4, nights_after=1, noise=0.01,
                z=57.7, kind="regression", better="lower", changes=(change,))
    return HistoryNote(experiment="exp", checkin_id=checkin_id, night="2026-06-05", nights=5,
                       previous_checkin_id="checkin_AM0100", previous_night="2026-06-04", steps=(step,), recent_steps=(),
                       since_last_night=(MetricDelta("m_a", "m", "inc_1", 3.0, 2.0), MetricDelta("m_a", "m", "other", 1.0, 1.0)),
                       changes=(Change("template", "", "a" * 64, "b" * 64),), variant_changes={"inc_1": (change,)},
                       rule="the rule", database="/x/history.duckdb", inputs=(), tool_version="0.1.0", git_commit="abc",
                       time="2026-06-05T01:00:00+00:00")


def test_the_report_escapes_the_history_and_shows_it_first(tmp_path: Path) -> None:
    folder = write_checkin(tmp_path / "logs", "2026-06-05", {"inc_1": [{"m_a": 3.0}], "other": [{"m_a": 1.0}]})
    checkin = load_checkin(folder)
    (folder / "history.json").write_bytes(history_document(_note(checkin.checkin_id)))
    assert load_history(folder) == _note(checkin.checkin_id)
    result = write_report(folder, pdf=False)
    tex = result.tex_path.read_text()
    assert "\\input{/etc/passwd}" not in tex and "}{\\end{document}" not in tex
    page1 = tex.split("\\paragraph{Headline numbers}")[0]
    assert tex_escape(f"{HOSTILE_KEY} 0.5 -> {HOSTILE_VALUE}") in page1
    assert "\\textbf{regression}" in page1 and "$+50.0$\\,\\%" in page1  # 2 -> 3, the note's numbers
    ctx = tex_context(checkin)
    assert ctx is not None and ctx["since"][0]["rows"][0]["cells"][1]["change"] == "$\\pm0$"


def test_the_wiki_line_names_the_block_variants_steps_only(tmp_path: Path) -> None:
    folder = write_checkin(tmp_path / "logs", "2026-06-05", {"inc_1": [{"m_a": 3.0}], "other": [{"m_a": 1.0}]})
    checkin = load_checkin(folder)
    (folder / "history.json").write_bytes(history_document(_note(checkin.checkin_id)))
    ctx = md_context(checkin, ["inc_1", "other"], ["m_a"])
    assert ctx is not None and [s["relative"] for s in ctx["steps"]] == ["+50.0%"]
    quiet = md_context(checkin, ["other"], [])
    assert quiet is not None and quiet["steps"] == [] and quiet["scope"] == "the summary metrics"
    from analysis.report.render import md_environment

    line = md_environment().get_template("evidence_history.md.j2").render(history=ctx)
    assert "`m_a` of `inc_1` 2 -> 3 (+50.0%, regression)" in line and "\\input" in line and "`" + HOSTILE_KEY in line
    # a history.json of another check-in (a copied folder) is not shown
    (folder / "history.json").write_bytes(history_document(_note("checkin_PM1111")))
    assert md_context(checkin, ["inc_1"], []) is None
