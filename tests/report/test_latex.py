"""The LaTeX report: layout, content, escaping of hostile strings, a real PDF compile."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis import cli
from analysis.provenance import sha256_file
from analysis.report import latex
from analysis.report.latex import ReportError, compile_pdf, write_report
from analysis.report.render import tex_escape

from .conftest import BASE_VARIANTS, seeded

HOSTILE = r"\input{/etc/passwd} $x_1$ & 50% #1 {a} ~b ^c \\d"
ASCII = "".join(chr(c) for c in range(32, 127)) + " a--b---c ``x'' <<y>> !` ?`"
HAVE_TEX = shutil.which("latexmk") is not None and shutil.which("pdftotext") is not None


def test_report_layout_and_content(checkin_dir: Path) -> None:
    res = write_report(checkin_dir, pdf=False)
    run = checkin_dir.parent
    assert res.tex_path == (run / "reports" / "run_PM0130" / "report.tex").resolve()
    assert res.pdf_path is None and "not requested" in res.pdf_skipped_reason
    tex = res.tex_path.read_text()
    assert "\\toprule" in tex and "\\usepackage{booktabs}" in tex
    assert tex_escape("breve_inspection_pass_v1") in tex and "duration = 60.0" in tex
    # the figure PDFs sit beside the .tex, byte-identical, and are included
    for name in ("s_min_J_overlay", "tracking_overlay"):
        copied = next(res.tex_path.parent.glob(f"fig*-{name.replace('_', '-')}.pdf"))
        assert sha256_file(copied) == sha256_file(checkin_dir / "figures" / f"{name}.pdf")
        assert f"{{{copied.name}}}" in tex
    page1, rest = tex.split("\\clearpage", 1)
    # page 1: every verdict, the incumbent marked, the summary metrics as the headline columns
    for claim, verdict in (("low_onset_beats_incumbent", "REJECT"), ("gentle_gain", "INCONCLUSIVE"),
                           ("damping_helps", "INCONCLUSIVE"), ("low_onset_off_proxy", "INCONCLUSIVE")):
        row = next(line for line in page1.splitlines() if line.startswith(f"\\texttt{{{tex_escape(claim)}}}\\newline"))
        runs = {"damping_helps": "5 vs 1 run", "low_onset_off_proxy": "0 vs 1 run"}.get(claim, "1 vs 1 run")
        assert f"& \\{verdict}{{}}\\newline{{\\footnotesize {runs}}} &" in row, row
    assert re.search(r"\\texttt\{incumbent\}\$\^\\dagger\$", page1)
    header = next(line for line in page1.splitlines() if line.startswith("variant &"))
    assert header.index("coverage") < header.index("pe\\brevechar{95}p99")
    # numbers come from metrics.json: 0.107 vs 0.178 is -39.9 %; on one run each the change has
    # no interval, so it is not coloured as better (the seeded test below is)
    assert "\\par $-39.9$\\,\\%" in page1 and "\\textcolor{better}{$-39.9$" not in page1
    # damping_seeds flew five runs, the others one: each row says its own
    assert "\\newline targeting=on, 1 run &" in page1 and "\\newline targeting=on, 5 runs &" in page1
    assert "fly at least 3 runs per side" in page1
    # the claims' sections, each with its distribution figure drawn from distributions.json
    section = rest.split(tex_escape("low_onset_beats_incumbent"), 1)[1].split("\\subsection{")[0]
    assert "\\REJECT{}" in section and "FAILS" in section
    dist = re.search(r"\\includegraphics\[width=\\linewidth\]\{(dist01-[A-Za-z0-9-]+\.pdf)\}", section)
    assert dist and (res.tex_path.parent / dist.group(1)).is_file()
    # the appendix: every metric, a row per variant
    appendix = rest.split("\\section{All metrics}")[1].split("\\section{Provenance}")[0]
    assert all(f"\\texttt{{{v.replace('_', chr(92) + 'brevechar{95}')}}}" in appendix for v in BASE_VARIANTS)
    # provenance: template hash and every log hash
    m = json.loads((checkin_dir / "manifest.json").read_text())
    assert m["template"]["sha256"] in tex
    assert all(log["sha256"] in tex for log in m["logs"])
    assert "agree; s\\brevechar{95}min\\brevechar{95}J and s\\brevechar{95}min\\brevechar{95}G collapse together" in tex


def test_page1_shows_each_value_with_its_spread_and_each_change_with_its_interval(make_checkin) -> None:
    """Five seeds each: the value +- the half-width of its t-interval (in percent), the change
    +- its paired interval's (in points), coloured only when that interval excludes no change."""
    from scipy import stats

    variants = {v: seeded(v) for v in ("incumbent", "gentle", "low_onset")}
    variants["damping_seeds"] = BASE_VARIANTS["damping_seeds"]
    folder = make_checkin(variants=variants)
    page1 = write_report(folder, pdf=False).tex_path.read_text().split("\\clearpage", 1)[0]
    inc = [s["pe_p99"] for s in variants["incumbent"]["seeds"]]
    gentle = [s["pe_p99"] for s in variants["gentle"]["seeds"]]
    half = stats.ttest_1samp(inc, 0).confidence_interval(0.95)
    spread = (half.high - half.low) / 2 / (sum(inc) / 5) * 100
    # every variant flew five runs: the header says it once, the rows their regime
    assert f"$\\pm${spread:.2g}\\%" in page1 and "variant, 5 runs each &" in page1 and "\\newline targeting=on &" in page1
    ci = stats.ttest_rel(gentle, inc).confidence_interval(0.95)
    ref = sum(inc) / 5
    change = (sum(gentle) / 5 - ref) / ref * 100
    half_points = (ci.high - ci.low) / 2 / ref * 100
    assert f"\\textcolor{{better}}{{\\mbox{{${change:+.1f}$}}\\allowbreak\\mbox{{${{\\pm}}{half_points:.1f}$\\%}}}}" in page1
    # damping_seeds scatters around the incumbent: its pe_p99 change's interval holds 0, black
    damping = next(line for line in page1.splitlines() if line.startswith("\\texttt{damping\\brevechar{95}seeds}"))
    assert "\\textcolor" not in damping.split("&")[2]


def test_missing_tex_engine_writes_tex_and_says_so(checkin_dir: Path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(latex.shutil, "which", lambda name: None)
    assert cli.main(["report", str(checkin_dir)]) == 0
    captured = capsys.readouterr()
    assert "PDF skipped" in captured.err and "latexmk" in captured.err
    assert (checkin_dir.parent / "reports" / "run_PM0130" / "report.tex").is_file()
    assert not (checkin_dir.parent / "reports" / "run_PM0130" / "report.pdf").exists()


def test_bad_checkin_id_is_a_clear_error(make_checkin, capsys) -> None:
    folder = make_checkin(checkin_id="checkin_0130")
    assert cli.main(["report", str(folder), "--no-pdf"]) == 2
    err = capsys.readouterr().err
    assert "manifest.json" in err and "checkin_0130" in err


def test_tampered_figure_is_refused(checkin_dir: Path) -> None:
    (checkin_dir / "figures" / "tracking_overlay.pdf").write_bytes(b"%PDF-1.4 changed")
    with pytest.raises(Exception, match="does not match the manifest"):
        write_report(checkin_dir, pdf=False)


#: every macro tex_escape may emit (a TeX special's glyph, a symbol, an accent, a break point)
_OURS = re.compile(r"\\brevechar\{\d+\}|\\allowbreak\{\}|\\(?:ldots|i|j|oe|OE)\{\}|\\ensuremath\{\^?\\?[A-Za-z]*\}"
                   r"|\\ensuremath\{-\}")
_ACCENT = re.compile(r"\\[`'^~\"=u.Hvrc]\{")


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=60))
def test_escape_leaves_no_live_command(text: str) -> None:
    out = tex_escape(text)
    stripped = _OURS.sub("", out)
    while _ACCENT.search(stripped):  # \v{c}, \'{\i{}} ...: an accent macro around one letter
        stripped = re.sub(r"\\[`'^~\"=u.Hvrc]\{([A-Za-z]?)\}", r"\1", stripped)
    assert "\\" not in stripped
    assert "{" not in stripped.replace("-{}", "") and "}" not in stripped.replace("-{}", "")
    assert not set("$&%#_^~") & set(stripped)


@pytest.mark.tex
@pytest.mark.skipif(not HAVE_TEX, reason="latexmk/pdftotext not installed")
def test_hostile_variant_compiles_literally_and_failed_compile_keeps_pdf(make_checkin, tmp_path: Path) -> None:
    variants = {"incumbent": BASE_VARIANTS["incumbent"], HOSTILE: BASE_VARIANTS["low_onset"]}
    claims = ("claims:\n  - id: hostile\n    candidate: '" + HOSTILE.replace("'", "''") + "'\n"
              f"    description: {json.dumps(ASCII)}\n"
              "    regime: {targeting: on}\n    improves: [{metric: pe_p99, direction: lower}]\n"
              "    gates: [{metric: coverage, op: '>=', value: 0.99}]\n")
    folder = make_checkin(variants=variants, claims=claims)
    res = write_report(folder)
    tex = res.tex_path.read_text()
    assert "\\input{/etc" not in tex and "/etc/passwd" in tex
    text = subprocess.run(["pdftotext", "-raw", str(res.pdf_path), "-"], capture_output=True, text=True, check=True).stdout
    assert HOSTILE in text
    # every printable ASCII character comes out of the PDF as itself (lines may break anywhere)
    assert "".join(ASCII.split()) in "".join(text.split())
    assert "root:" not in text  # /etc/passwd was not read
    good = res.pdf_path.read_bytes()
    # a broken .tex: the compile fails with the first '!' line, the good PDF stays
    res.tex_path.write_text(tex.replace("\\end{document}", "\\undefinedbrevemacro\n\\end{document}"))
    with pytest.raises(ReportError, match=r"! Undefined control sequence. \(l\.\d+ \\undefinedbrevemacro"):
        compile_pdf(res.tex_path, sorted(p for p in res.tex_path.parent.glob("*.pdf") if p.name != "report.pdf"))
    assert res.pdf_path.read_bytes() == good
    assert not list(res.tex_path.parent.glob(".compile-*"))


def test_unreadable_claims_do_not_stop_the_report(make_checkin) -> None:
    folder = make_checkin(claims="claims:\n  - id: bad\n    candidate: low_onset\n    regime: {targeting: on}\n    gates: [{metric: no_such_metric, op: '<=', value: 1}]\n")
    res = write_report(folder, pdf=False)
    tex = res.tex_path.read_text()
    assert "The claims could not be read" in tex and "no\\brevechar{95}such\\brevechar{95}metric" in tex
    assert "\\toprule" in tex


def test_first_error_quotes_the_bang_line() -> None:
    from analysis.report.latex import first_error

    log = "This is pdfTeX\n(./report.tex\n! Undefined control sequence.\nl.42 \\undefinedbrevemacro\n\n! Emergency stop.\n"
    assert first_error(log) == "! Undefined control sequence. (l.42 \\undefinedbrevemacro)"
    assert first_error("all good\n") == "no '!' line in the log"


@pytest.mark.tex
@pytest.mark.skipif(not HAVE_TEX, reason="latexmk not installed")
def test_compile_timeout_is_a_clear_error(tmp_path: Path) -> None:
    tex = tmp_path / "report.tex"
    tex.write_text("\\documentclass{article}\\begin{document}\\def\\loop{\\loop}\\loop\\end{document}\n")
    with pytest.raises(ReportError, match=r"did not finish within 2 s; report.pdf not updated"):
        compile_pdf(tex, [], timeout_s=2)
    assert not (tmp_path / "report.pdf").exists() and not list(tmp_path.glob(".compile-*"))


@pytest.mark.skipif(not HAVE_TEX, reason="latexmk not installed")
def test_checkin_report_alone_exits_1_on_a_failed_compile_keeping_the_tex(checkin_dir: Path, tmp_path: Path,
                                                                           monkeypatch, capsys) -> None:
    """A report that cannot compile is "done, but failing" as in the nightly: exit 1 (was 2,
    "nothing done"), pdflatex's error in one line, the source it refers to kept beside its log,
    the page still written with --html; a folder that is no check-in stays exit 2."""
    import analysis.report.render as render

    broken = tmp_path / "templates"
    shutil.copytree(render.TEMPLATES_DIR, broken)
    page = broken / "report.tex.j2"
    page.write_text(page.read_text().replace("\\begin{document}", "\\begin{document}\n\\undefinedbrevemacro", 1))
    monkeypatch.setattr(render, "TEMPLATES_DIR", broken)
    capsys.readouterr()
    assert cli.main(["report", str(checkin_dir), "--html"]) == cli.EXIT_INCOMPLETE
    out, err = capsys.readouterr()
    said = [line for line in err.splitlines() if line.startswith("checkin report: ")]
    assert len(said) == 1 and "! Undefined control sequence." in said[0], err
    (failed,) = (checkin_dir.parent / "reports").glob("run_*/report.failed.tex")
    assert "\\undefinedbrevemacro" in failed.read_text() and failed.with_name("report.log").is_file()
    assert f"wrote {failed}" in out and (checkin_dir / "index.html").is_file()
    assert not list((checkin_dir.parent / "reports").glob("run_*/report.pdf"))
    assert cli.main(["report", str(tmp_path)]) == cli.EXIT_ERROR  # bad input: nothing done
