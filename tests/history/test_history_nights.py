"""Eleven simulated nights through `checkin nightly`, the incumbent's Gamma onset floor lowered
0.05 -> 0.020 on the seventh: the history finds the step on that night, for the metrics that
moved and only those, names the parameter, and finds nothing for the untouched variant or on
any other night. Every number is checked against the check-in folders read through the
contract (not through the store)."""
from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from history_synth import demo_template_for

from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.contract.history import Change, load_history
from analysis.demo.nights import simulate_nights
from analysis.provenance import sha256_file
from analysis.report.render import fmt_number, tex_escape

NIGHTS = [f"2026-02-{d:02d}" for d in range(1, 12)]
CHANGE_AT = 6                                    # the seventh night, 2026-02-07
KEY = "controller.base.gamma_regularization.floor"
EXPERIMENT = "demo_inspection"
#: the better direction of each summary metric as the demo template states it: the metrics' own
#: `direction`, and for reach_p99 (which has none) its claims' gate `reach_p99 <= 0.45`
BETTER = {"pe_p99": "lower", "pe_median": "lower", "s_min_J_min": "higher", "s_min_J_frac_below": "lower",
          "s_min_G_min": "higher", "reach_p99": "lower", "coverage": "higher", "z_b_p99": "lower"}
WIKI_PAGE = """# Onset floor

<!-- evidence:begin id=floor metrics=pe_median,pe_p99 variants=incumbent,low_onset experiment=demo_inspection -->
<!-- evidence:end -->
"""


@pytest.fixture(scope="module")
def sequence(tmp_path_factory: pytest.TempPathFactory) -> dict:
    base = tmp_path_factory.mktemp("nights")
    logs = simulate_nights(base / "logs_in", NIGHTS, variants=["incumbent", "low_onset"], seeds=2, duration=6.0,
                           rate=25.0, changes={NIGHTS[CHANGE_AT]: {"incumbent": {KEY: 0.02}}})
    project = base / "project"
    template = demo_template_for(["incumbent", "low_onset"], base / "template")
    (project / "wiki" / "assets").mkdir(parents=True)
    (project / "wiki" / "floor.md").write_text(WIKI_PAGE)
    codes, outs = [], []
    for i, night in enumerate(NIGHTS):
        pdf = i == CHANGE_AT and shutil.which("latexmk") is not None
        args = ["nightly", str(template), "--logs", str(logs[night]), "--date", night, "--wiki", str(project / "wiki"), "--jobs", "1",
                "--project", str(project), "--fail-on-regression", *([] if pdf else ["--no-pdf"])]
        import contextlib
        import io

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            codes.append(cli_main(args))
        outs.append(buf.getvalue())
        if i == CHANGE_AT:
            page_then = (project / "wiki" / "floor.md").read_text()
    folders = [next((project / "logs").glob(f"logs_{_day(n)}/{EXPERIMENT}/run/checkin_*")) for n in NIGHTS]
    return {"project": project, "root": project / "logs", "codes": codes, "outs": outs, "folders": folders,
            "page_then": page_then}


def _day(night: str) -> str:
    from datetime import date

    d = date.fromisoformat(night)
    return f"{d.strftime('%b')}{d.strftime('%d')}_{d.strftime('%y')}"


def _independent(folders: list[Path]) -> tuple[dict, list[str]]:
    """Per (variant, metric), each night's level from the folders themselves (Checkin.mean)."""
    cks = [load_checkin(f, verify_figures=False) for f in folders]
    summary = list(cks[-1].manifest.summary_metrics)
    levels = {(v, m): [ck.mean(v, m) for ck in cks] for v in ("incumbent", "low_onset") for m in summary}
    return levels, summary


def _mean(xs: list[float]) -> float:
    return math.fsum(xs) / len(xs)


def test_the_step_is_found_on_its_night_for_the_metrics_that_moved(sequence: dict, capsys) -> None:
    levels, summary = _independent(sequence["folders"])
    moved = {}
    for m in summary:
        xs = levels["incumbent", m]
        before, after = _mean(xs[:CHANGE_AT]), _mean(xs[CHANGE_AT:])
        rel = abs(after - before) / max(abs(before), abs(after)) if (before, after) != (0, 0) else 0.0
        assert rel > 0.08 or rel < 0.03, f"{m}: a {rel:.1%} shift is too near the 5 % gate for this scenario"
        if rel > 0.08:
            moved[m] = (before, after)
    # the floor moves most of the summary, not the EE error's tail (pe_p99 shifts about 3 %) nor coverage
    # (in this 6 s pass the camera never acquires the target: 0 on every night)
    assert set(moved) == set(summary) - {"pe_p99", "coverage"}, moved
    capsys.readouterr()
    assert cli_main(["history", "--root", str(sequence["root"]), "--experiment", EXPERIMENT, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    steps = out["steps"]
    assert {s["metric"] for s in steps} == set(moved)
    for s in steps:
        assert (s["variant"], s["night"], s["previous_night"]) == ("incumbent", NIGHTS[CHANGE_AT], NIGHTS[CHANGE_AT - 1])
        assert (s["nights_before"], s["nights_after"]) == (CHANGE_AT, len(NIGHTS) - CHANGE_AT)
        before, after = moved[s["metric"]]
        assert s["before"] == pytest.approx(before, rel=1e-12, abs=1e-15)
        assert s["after"] == pytest.approx(after, rel=1e-12, abs=1e-15)
        assert [Change.from_dict(c, "c") for c in s["changes"]] == [Change("parameter", KEY, 0.05, 0.02)]
        better = BETTER.get(s["metric"])
        worse = (after > before) if better == "lower" else (after < before)
        assert s["kind"] == ("change" if better is None else "regression" if worse else "improvement")
    # the table the command prints is the folders' numbers
    for m in summary:
        for v in ("incumbent", "low_onset"):
            assert out["metrics"][m]["values"][v] == pytest.approx(levels[v, m], rel=1e-12, abs=1e-15)
    assert out["nights"] == NIGHTS
    # each claim's verdict per night, as each night's verdicts.json recorded it
    cks = [load_checkin(f, verify_figures=False) for f in sequence["folders"]]
    assert out["verdicts"] == {v.claim_id: [next(x.verdict for x in ck.verdicts if x.claim_id == v.claim_id) for ck in cks]
                               for v in cks[-1].verdicts}


def test_the_nightly_says_it_on_that_night_and_only_then(sequence: dict) -> None:
    codes = sequence["codes"]
    # --fail-on-regression: the change night exits 1 (reach_p99 got worse), no other night does
    assert codes == [0] * CHANGE_AT + [1] + [0] * (len(NIGHTS) - CHANGE_AT - 1), codes
    assert "metric(s) stepped on this night (--fail-on-regression)" not in sequence["outs"][CHANGE_AT]  # stderr
    for i, folder in enumerate(sequence["folders"]):
        note = load_history(folder)
        assert note is not None and note.night == NIGHTS[i] and note.nights == i + 1
        if i != CHANGE_AT:
            assert note.steps == (), (NIGHTS[i], note.steps)
    note = load_history(sequence["folders"][CHANGE_AT])
    assert note is not None
    assert all(s.nights_after == 1 and s.variant == "incumbent" for s in note.steps)
    tonight = load_checkin(sequence["folders"][CHANGE_AT], verify_figures=False)
    before = load_checkin(sequence["folders"][CHANGE_AT - 1], verify_figures=False)
    for s in note.steps:
        assert s.after == pytest.approx(tonight.mean("incumbent", s.metric), rel=1e-12)
    # since last night: the headline values of both nights, and what changed (the parameter, for the incumbent only)
    assert note.previous_checkin_id == before.checkin_id and note.previous_night == NIGHTS[CHANGE_AT - 1]
    for d in note.since_last_night:
        assert (d.value, d.previous) == (tonight.mean(d.variant, d.metric), before.mean(d.variant, d.metric))
    assert dict(note.variant_changes) == {"incumbent": (Change("parameter", KEY, 0.05, 0.02),)}
    assert note.changes == ()
    later = load_history(sequence["folders"][CHANGE_AT + 1])
    assert later is not None and {s.metric for s in later.recent_steps} == {s.metric for s in note.steps}
    assert "step(s) on this night" in sequence["outs"][CHANGE_AT] and KEY in sequence["outs"][CHANGE_AT]


def test_the_report_and_the_wiki_show_the_step(sequence: dict) -> None:
    folder = sequence["folders"][CHANGE_AT]
    report = next(folder.parent.glob("reports/run_*"))
    tex = (report / "report.tex").read_text()
    page1 = tex.split("\\paragraph{Headline numbers}")[0]
    assert "step(s) on this night" in page1 and "Since last night" in page1
    assert tex_escape(f"{KEY} 0.05 -> 0.02") in page1  # every string through the report's escaping
    if shutil.which("latexmk"):
        assert (report / "report.pdf").read_bytes()[:5] == b"%PDF-"
    quiet = next(sequence["folders"][2].parent.glob("reports/run_*"))
    assert "No step on this night" in (quiet / "report.tex").read_text()
    # the wiki was placed from the last night: no step then; the change night's line named the step
    page = (sequence["project"] / "wiki" / "floor.md").read_text()
    assert f"no step on {NIGHTS[-1]} in these metrics" in page
    (line,) = [x for x in sequence["page_then"].splitlines() if x.startswith("*History")]
    tonight = load_checkin(folder, verify_figures=False)
    assert line.startswith(f"*History ({CHANGE_AT + 1} nights of `{EXPERIMENT}`):* on {NIGHTS[CHANGE_AT]}: `pe_median` of")
    assert f"-> {fmt_number(tonight.mean('incumbent', 'pe_median'))}" in line and f"`{KEY} 0.05 -> 0.02`" in line
    assert "pe_p99" not in line  # the block asks for pe_p99 too, but it did not step


def test_the_trend_figure_carries_its_provenance(sequence: dict, capsys) -> None:
    root = sequence["root"]
    assert cli_main(["history", "--root", str(root), "--experiment", EXPERIMENT, "--metric", "pe_median", "z_b_p99"]) == 0
    text = capsys.readouterr().out
    assert f"* improvement on {NIGHTS[CHANGE_AT]} (incumbent)" in text and KEY in text
    out = root / "history" / EXPERIMENT
    side = json.loads((out / "trends.json").read_text())
    assert side["sha256_png"] == sha256_file(out / "trends.png") and side["sha256_pdf"] == sha256_file(out / "trends.pdf")
    assert [i["night"] for i in side["inputs"]] == NIGHTS
    for entry, folder in zip(side["inputs"], sequence["folders"], strict=True):
        assert entry["sha256"] == sha256_file(folder / "manifest.json")
    assert side["metrics"] == ["pe_median", "z_b_p99"] and {"tool_version", "git_commit", "time"} <= set(side)
