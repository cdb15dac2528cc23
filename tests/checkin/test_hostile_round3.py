"""Hostile and unlucky inputs, round three (issue 25): the findings of the check-in.

Each test names its finding and fails on the code before its fix (checked against 1c1e135).
The reader's findings are tests/ingest/test_schema_bounds.py.
"""
from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from analysis.checkin.orchestrator import run_checkin
from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.provenance import REPO_ROOT
from analysis.resources import DEMO_TEMPLATE
from tests.ros2_std import copy_log

SEP = "=" * 80


def rewrite_log(src: Path, dst: Path, schema_of: Callable[[str, bytes], bytes]) -> Path:
    """Copy an MCAP log record by record, each channel's schema data replaced by ``schema_of(topic, data)``."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        writer = Writer(out)
        writer.start(profile=reader.get_header().profile, library="test")
        channels: dict[int, int] = {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if channel.id not in channels:
                sid = writer.register_schema(schema.name, schema.encoding, schema_of(channel.topic, schema.data))
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, sid,
                                                               dict(channel.metadata))
            writer.add_message(channels[channel.id], log_time=msg.log_time, data=msg.data,
                               publish_time=msg.publish_time, sequence=msg.sequence)
        for meta in reader.iter_metadata():
            writer.add_metadata(meta.name, dict(meta.metadata))
        writer.finish()
    return dst


def fanned_out(text: bytes, k: int = 15) -> bytes:
    """The schema with two fields of a type fanning out to 2**k leaves added to its main type."""
    main, *deps = text.decode().split(SEP)
    parts = [main.rstrip("\n") + "\nbomb/T1 a\nbomb/T1 b\n", *(SEP + d for d in deps)]
    parts += [f"{SEP}\nMSG: bomb/T{i}\nbomb/T{i + 1} a\nbomb/T{i + 1} b\n" for i in range(1, k)]
    parts.append(f"{SEP}\nMSG: bomb/T{k}\nfloat64 x\n")
    return "".join(parts).encode()


def test_finding_a_channel_refused_in_every_log_is_reported_with_its_real_cause(demo_logs: Path, tmp_path: Path,
                                                                               capsys) -> None:
    """Finding: a channel refused for schema fan-out in every log was reported by the preflight as
    "topic ... has no field 'phase' ... fields: " (an empty list: the refusal had stored an empty
    field set). Now each run fails with the real cause: the type and the bound."""
    logs = tmp_path / "logs"
    logs.mkdir()
    for v in ("incumbent", "low_onset"):
        rewrite_log(demo_logs / f"{v}.mcap", logs / f"{v}.mcap",
                    lambda topic, data: fanned_out(data) if topic == "/breve/mission/phase" else data)
    code = cli_main(["run", str(DEMO_TEMPLATE), "--logs", str(logs), "--out", str(tmp_path / "out"), "--no-cache",
                     "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == 1 and "has no field" not in err, err
    runs = load_checkin(tmp_path / "out").runs
    assert [r.status for r in runs] == ["failed", "failed"]
    for r in runs:
        assert r.reasons[-1] == (f"{r.log}: channel /breve/mission/phase: type breve_msgs/MissionPhase expands to more "
                                 "than 10000 fields (Limits.max_schema_fields); not decoded")


# --- names that are not UTF-8 -----------------------------------------------------------------

BAD = os.fsdecode(b"fl\xffoor")  # the name as Python holds it (a lone surrogate for the 0xff byte)
SHOWN = "fl\\xffoor"  # as every output writes it (analysis.fsutil.fs_text)


def test_finding_a_log_name_that_is_not_utf8_reaches_every_output_as_text(demo_logs: Path, tmp_path: Path,
                                                                         monkeypatch, capsys) -> None:
    """Finding: a log file name holding bytes that are not UTF-8 (legal on Linux) made ``run`` and
    ``nightly`` die with a TypeError traceback in the result cache's packing; nothing was checked
    in, the good logs included. Now the name reaches every output as text, its bytes as ``\\xNN``
    escapes: the runs, the manifest, the tables, the terminal, the report, the ledgers, the wiki
    and the history; the other runs are checked in as they would be without it."""
    import duckdb

    logs = tmp_path / "logs_in"
    logs.mkdir()
    for p in demo_logs.glob("*.mcap"):
        shutil.copy(p, logs / p.name)
    copy_log(demo_logs / "floor_0p030.mcap", logs / f"{BAD}.mcap", lambda name, values: None)  # named by its file
    shutil.copytree(REPO_ROOT / "wiki", tmp_path / "wiki", ignore=shutil.ignore_patterns("assets", "pickplace.md"))
    (tmp_path / "wiki" / "assets").mkdir()
    monkeypatch.chdir(tmp_path)
    code = cli_main(["nightly", "--logs", str(logs), "--date", "2026-12-14", "--wiki", str(tmp_path / "wiki"),
                     "--jobs", "1", "--no-pdf"])
    out, err = capsys.readouterr()
    assert code == 0 and "Traceback" not in err, err
    assert f"  {SHOWN} " in out  # the terminal table
    (folder,) = (tmp_path / "logs" / "logs_Dec14_26" / "demo_inspection" / "run").glob("checkin_*")
    checkin = load_checkin(folder)
    runs = {r.variant: r for r in checkin.runs}
    assert runs[SHOWN].log == str(logs / f"{SHOWN}.mcap") and runs[SHOWN].identity == "file name"
    assert all(r.status == "ok" for r in runs.values()) and len(runs) == 10
    assert str(logs / f"{SHOWN}.mcap") in {e.path for e in checkin.manifest.logs}
    import pyarrow.parquet as pq

    assert SHOWN in set(pq.read_table(folder / "metrics.parquet").column("variant").to_pylist())
    assert SHOWN in (folder / "metrics.csv").read_text()
    alone = run_checkin(DEMO_TEMPLATE, logs=demo_logs, out=tmp_path / "alone", cache_dir=False, jobs=1, progress=False)
    strip = ("log",)
    assert [r.to_dict() for r in alone.records] == [r.to_dict() for r in checkin.metrics if r.variant != SHOWN]
    assert [{k: v for k, v in r.to_dict().items() if k not in strip} for r in alone.runs] == \
        [{k: v for k, v in r.to_dict().items() if k not in strip} for r in checkin.runs if r.variant != SHOWN]
    report = next((folder.parent / "reports").glob("run_*")) / "report.tex"
    assert "fl\\brevechar{92}xffoor" in report.read_text()
    with duckdb.connect(str(tmp_path / "logs" / "history.duckdb"), read_only=True) as db:
        assert db.execute("select count(*) from runs where variant = ?", [SHOWN]).fetchone() == (1,)



def test_fs_text_escapes_only_the_bytes_that_are_not_utf8() -> None:
    """The rule every output uses: valid text is unchanged; each byte that is not UTF-8 is ``\\xNN``
    (recoverable: the escapes are the raw bytes); a dataclass is rebuilt only where it changes."""
    from dataclasses import dataclass

    from analysis.fsutil import fs_text, texts

    assert fs_text("café/плохо.mcap") == "café/плохо.mcap"
    raw = b"a\xff\xfeb\xc3(.mcap"
    shown = fs_text(os.fsdecode(raw))
    assert shown == "a\\xff\\xfeb\\xc3(.mcap" and shown.encode("utf-8")
    assert shown.encode().decode("unicode_escape").encode("latin-1") == raw

    @dataclass(frozen=True)
    class R:
        name: str
        tags: tuple[str, ...]
        meta: dict[str, str]

    same = R("ok", ("x",), {"k": "v"})
    assert texts(same) is same
    assert texts(R(BAD, (BAD,), {BAD: BAD})) == R(SHOWN, (SHOWN,), {SHOWN: SHOWN})


# --- the report: long names, pdflatex's real error, a compile that fails ----------------------

needs_tex = pytest.mark.skipif(shutil.which("latexmk") is None, reason="no TeX engine")


@needs_tex
def test_finding_a_250000_character_variant_and_a_900_kb_title_compile_shortened_in_the_tex(
        demo_logs: Path, tmp_path: Path, capsys) -> None:
    """Finding: a 250,000-character variant name in a log's metadata (or a 900 kB title) made every
    report fail ("PDF compile failed ... no '!' line", exit 2 after the check-in was written): a line
    of the .tex past pdflatex's buffer. Now the .tex shortens every long value (the name's full form
    listed up to 300 characters with its length, any value cut at 2,000) and no .tex line nears the
    buffer; runs.json and the manifest keep the name and title whole; the PDF compiles."""
    long_name, title = "v" * 250_000, "T" * 900_000
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(demo_logs / "incumbent.mcap", logs / "incumbent.mcap")
    copy_log(demo_logs / "low_onset.mcap", logs / "long.mcap", lambda name, values: {**values, "variant": long_name})
    template = tmp_path / "t.yaml"
    text = DEMO_TEMPLATE.read_text()
    template.write_text(text.replace('title: "Demo inspection pass: nightly check-in"', f'title: "{title}"', 1))
    folder = tmp_path / "out" / "run" / "checkin_AM0101"
    assert cli_main(["run", str(template), "--logs", str(logs), "--out", str(folder), "--no-cache", "--jobs", "1"]) == 0
    assert cli_main(["report", str(folder)]) == 0, capsys.readouterr().err
    checkin = load_checkin(folder)
    assert long_name in {r.variant for r in checkin.runs} and checkin.manifest.title == title
    (report,) = (folder.parent / "reports").glob("run_*")
    assert (report / "report.pdf").read_bytes()[:5] == b"%PDF-"
    tex = (report / "report.tex").read_text()
    from analysis.report.render import tex_escape

    longest = max(map(len, tex.splitlines()))
    assert longest < 20_000, longest
    joined = tex.replace("\\allowbreak{}", "").replace("%\n", "")  # the break points and line ends TeX drops
    assert "v" * 300 in joined and "T" * 300 in joined  # the listing of full names, the title
    assert not ("v" * 301 in joined or "T" * 301 in joined)
    for n in ("250,000", "900,000"):
        marker = tex_escape(f"[{n} characters in all; the check-in's JSON files hold it whole]")
        assert marker in tex, marker


def test_first_error_finds_the_bang_after_page_numbers() -> None:
    """pdflatex prints a line past its buffer on its terminal only, after the page numbers of the
    line: ``[9]! Unable to read an entire line---bufsize=200000.``"""
    from analysis.report.latex import first_error

    assert first_error("Overfull\n[9]! Unable to read an entire line---bufsize=200000.\n") == \
        "! Unable to read an entire line---bufsize=200000."
    assert first_error("(./report.tex [1] [2]! Undefined control sequence.\nl.42 \\foo\n") == \
        "! Undefined control sequence. (l.42 \\foo)"
    assert first_error("a (parenthesis!) is not an error\n") == "no '!' line in the log"


@needs_tex
def test_finding_a_failed_compile_says_pdflatexs_real_error(tmp_path: Path) -> None:
    """Finding: the compile of a .tex line past pdflatex's buffer failed with "no '!' line in the
    log": the real error is only on pdflatex's terminal. It is quoted now."""
    from analysis.report.latex import CompileError, compile_pdf

    tex = tmp_path / "report.tex"
    body = "\\documentclass{article}\\begin{document}\n" + "x" * 250_000 + "\n\\end{document}\n"
    with pytest.raises(CompileError) as ei:
        compile_pdf(tex, [], tex=body)
    assert "PDF compile failed: ! Unable to read an entire line---bufsize=200000" in str(ei.value)
    assert ei.value.failed_tex == tmp_path / "report.failed.tex" and ei.value.failed_tex.read_text() == body
    assert not tex.exists() and not (tmp_path / "report.pdf").exists()


@needs_tex
def test_finding_a_report_that_cannot_compile_is_exit_1_with_the_checkin_verdicts_and_summary(
        demo_logs: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    """Finding: a report that could not compile made the nightly exit 2 ("nothing done") after the
    check-in, verdicts, ledgers and history were written, and its summary was never printed. Now
    the nightly goes on: the summary is printed, the wiki placed, and it exits 1 naming
    pdflatex's error; the check-in and its verdicts are kept."""
    import analysis.report.render as render

    broken = tmp_path / "templates"
    shutil.copytree(render.TEMPLATES_DIR, broken)
    page = broken / "report.tex.j2"
    page.write_text(page.read_text().replace("\\begin{document}", "\\begin{document}\n\\undefinedbrevemacro", 1))
    monkeypatch.setattr(render, "TEMPLATES_DIR", broken)
    shutil.copytree(REPO_ROOT / "wiki", tmp_path / "wiki", ignore=shutil.ignore_patterns("assets", "pickplace.md"))
    (tmp_path / "wiki" / "assets").mkdir()
    monkeypatch.chdir(tmp_path)
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(tmp_path / "wiki"),
                     "--jobs", "1"])
    out, err = capsys.readouterr()
    assert code == 1, err
    assert "Claims:" in out and "REJECT       low_onset_beats_incumbent" in out and "wiki-check: OK" in out
    assert "the PDF did not compile" in out
    said = [line for line in err.splitlines() if line.startswith("nightly: the report did not compile: ")]
    assert len(said) == 1 and "! Undefined control sequence." in said[0] and "undefinedbrevemacro" in said[0]
    (folder,) = (tmp_path / "logs" / "logs_Dec14_26" / "demo_inspection" / "run").glob("checkin_*")
    assert load_checkin(folder).adjudication is not None
    assert "low_onset_beats_incumbent" in (folder.parents[2] / "CLAIMS.md").read_text()
    assert folder.name in (tmp_path / "wiki" / "onset_footgun.md").read_text()


# --- the nightly's preconditions, the history's paths, the dates -------------------------------

def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every path below ``root`` with its size and mtime (what a stage that wrote nothing leaves)."""
    return {str(p.relative_to(root)): (p.lstat().st_size, p.lstat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.fixture()
def night_world(demo_logs: Path, tmp_path: Path, monkeypatch) -> Path:
    """A folder to run the nightly in, with a copy of the wiki (its pages, no assets)."""
    shutil.copytree(REPO_ROOT / "wiki", tmp_path / "wiki", ignore=shutil.ignore_patterns("assets", "pickplace.md"))
    (tmp_path / "wiki" / "assets").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_finding_a_wiki_that_cannot_be_written_is_refused_before_the_first_write(night_world: Path, demo_logs: Path,
                                                                               monkeypatch, capsys) -> None:
    """Finding: with a wiki folder the user cannot write, the nightly checked in, adjudicated
    (ledgers appended), appended the history and compiled the report, then failed placing with
    exit 2 ("nothing done") and never printed its summary. The wiki's writability is now a
    precondition: one line, exit 2, nothing written. (EACCES is faked: the suite may run as root.)"""
    import errno
    import tempfile

    wiki = night_world / "wiki"
    real_access, real_mkstemp = os.access, tempfile.mkstemp

    def access(path, mode, *a, **k):
        if Path(path).resolve() in (wiki.resolve(), (wiki / "assets").resolve()) and mode & os.W_OK:
            return False
        return real_access(path, mode, *a, **k)

    def mkstemp(*a, **k):
        if Path(k.get("dir") or ".").resolve() in (wiki.resolve(), (wiki / "assets").resolve()):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(k.get("dir")))
        return real_mkstemp(*a, **k)

    monkeypatch.setattr(os, "access", access)
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    before = _tree(night_world)
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(wiki), "--jobs", "1",
                     "--no-pdf"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0] == (f"checkin nightly: error: {wiki}: the wiki cannot be written (placing the evidence would fail "
                      "after the check-in): make it writable, or pass --wiki DIR")
    assert _tree(night_world) == before


def test_a_wiki_the_permission_bits_call_writable_but_that_refuses_a_file_stops_the_nightly(
        night_world: Path, demo_logs: Path, monkeypatch, capsys) -> None:
    """The permission bits are not the answer (root, an immutable folder, an ACL, a network
    filesystem): ``os.access`` says yes, the first file made in the wiki fails. The precondition
    tries to make one, so the nightly still stops before any write, and its probe leaves nothing."""
    import errno
    import tempfile

    wiki = night_world / "wiki"
    real_mkstemp = tempfile.mkstemp

    def mkstemp(*a, **k):
        if Path(k.get("dir") or ".").resolve() == (wiki / "assets").resolve():
            raise OSError(errno.EPERM, os.strerror(errno.EPERM), str(k.get("dir")))
        return real_mkstemp(*a, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    before = _tree(night_world)
    assert os.access(wiki / "assets", os.W_OK | os.X_OK)
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(wiki), "--jobs", "1",
                     "--no-pdf"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == [f"checkin nightly: error: {wiki / 'assets'}: the wiki cannot be written (placing the "
                                 "evidence would fail after the check-in): make it writable, or pass --wiki DIR"]
    assert _tree(night_world) == before


def test_an_output_root_the_permission_bits_call_writable_but_that_refuses_a_file_stops_the_nightly(
        night_world: Path, demo_logs: Path, monkeypatch, capsys) -> None:
    """The output root (still to be made: its nearest folder is the project) is tried as the
    wiki is: ``os.access`` says yes, the first file made there fails, the nightly stops before
    any write with one line naming it."""
    import errno
    import tempfile

    real_mkstemp = tempfile.mkstemp

    def mkstemp(*a, **k):
        if Path(k.get("dir") or ".").resolve() == night_world.resolve():
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(k.get("dir")))
        return real_mkstemp(*a, **k)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    before = _tree(night_world)
    assert os.access(night_world, os.W_OK | os.X_OK)
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(night_world / "wiki"),
                     "--jobs", "1", "--no-pdf"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].endswith("the output root cannot be written"), err
    assert _tree(night_world) == before


def test_finding_history_store_symlinked_outside_stops_the_nightly_before_any_write(night_world: Path, demo_logs: Path,
                                                                                  tmp_path: Path, capsys) -> None:
    """Finding (the history's paths): ``history.duckdb`` a symlink leaving the output root made the
    nightly's append write a database elsewhere. The nightly now refuses it with its other
    preconditions: one line, nothing written, nothing created where it points."""
    root = night_world / "logs"
    root.mkdir()
    target = tmp_path / "elsewhere.duckdb"
    (root / "history.duckdb").symlink_to(target)
    before = _tree(night_world)
    code = cli_main(["nightly", "--logs", str(demo_logs), "--date", "2026-12-14", "--wiki", str(night_world / "wiki"),
                     "--jobs", "1", "--no-pdf"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "history database resolves to" in err[0] and "outside" in err[0], err
    assert _tree(night_world) == before and not target.exists()


@pytest.mark.parametrize("date", ["2126-12-01", "1926-12-01", "0001-01-01", "1999-12-31"])
def test_finding_a_date_outside_the_century_is_refused_in_one_line(two_logs: Path, tmp_path: Path, capsys,
                                                                   date: str) -> None:
    """Finding: day folders name a night with a two-digit year: ``--date 2126-12-01`` (or 1926-12-01)
    landed in 2026-12-01's folder and appended to that night's CLAIMS.md while the history filed it
    as 2126; ``--date 0001-01-01`` was recorded as "1-01-01", which the history then refused. The
    folders keep their names (every existing night reads as it is) and a night outside
    2000-01-01..2099-12-31 is refused in one line before anything is written."""
    root = tmp_path / "project"
    root.mkdir()
    before = _tree(tmp_path)
    code = cli_main(["run", str(DEMO_TEMPLATE), "--logs", str(two_logs), "--date", date, "--no-cache", "--jobs", "1",
                     "--project", str(root)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0] == (f"checkin run: error: --date {date}: outside 2000-01-01..2099-12-31: day folders name a night "
                      "logs_<Mon><DD>_<YY> (a two-digit year), one night only within this century")
    assert _tree(tmp_path) == before


def test_the_edges_of_the_century_name_their_own_folders() -> None:
    from datetime import datetime

    from analysis.contract.layout import day_folder_name

    assert day_folder_name(datetime(2000, 1, 1)) == "logs_Jan01_00"
    assert day_folder_name(datetime(2099, 12, 31)) == "logs_Dec31_99"
    assert day_folder_name(datetime(2026, 12, 14)) == "logs_Dec14_26"  # today's names, unchanged
    with pytest.raises(ValueError, match="outside 2000-01-01..2099-12-31"):
        day_folder_name(datetime(2126, 12, 1))


# --- evidence hidden by a stray fence -------------------------------------------------------------

BLOCK = ("<!-- evidence:begin id=track metrics=pe_p99 variants=incumbent,low_onset -->\n"
         "<!-- evidence:end -->\n")


@pytest.mark.parametrize("fence", ["unclosed", "balanced by accident"])
def test_finding_evidence_hidden_by_a_stray_fence_is_reported(two_logs: Path, tmp_path: Path, capsys,
                                                              fence: str) -> None:
    """Finding: an unclosed code fence left above an evidence block turned the block into text:
    ``place`` stopped updating it and ``wiki-check --checkin`` said OK while the page showed a
    number the check-in does not have. Now wiki-check reports the fence (``unclosed-fence``), or
    the placed evidence inside one (``fenced-evidence``, when a later fence closes it by accident),
    and ``place`` says why it left the block."""
    folder = tmp_path / "out" / "checkin_AM0101"
    assert cli_main(["run", str(DEMO_TEMPLATE), "--logs", str(two_logs), "--out", str(folder), "--no-cache",
                     "--jobs", "1"]) == 0
    wiki = tmp_path / "wiki"
    (wiki / "assets").mkdir(parents=True)
    page = wiki / "page.md"
    page.write_text("# Tracking\n\n" + BLOCK)
    assert cli_main(["place", str(folder), "--wiki", str(wiki)]) == 0
    assert cli_main(["wiki-check", "--wiki", str(wiki), "--checkin", str(folder)]) == 0
    placed = page.read_text()
    shown = placed.split("| `pe_p99` | m | ")[1].split(" |")[0]
    tampered = placed.replace(f"| `pe_p99` | m | {shown} |", "| `pe_p99` | m | 9.999 |")  # a number no check-in has
    after = "\nSee the code:\n\n```python\nprint(1)\n```\n" if fence != "unclosed" else ""
    page.write_text(tampered.replace("<!-- evidence:begin", "```\nleft open by an edit\n\n<!-- evidence:begin", 1) + after)
    capsys.readouterr()
    assert cli_main(["wiki-check", "--wiki", str(wiki), "--checkin", str(folder)]) == 1
    out = capsys.readouterr()
    kind = "unclosed-fence" if fence == "unclosed" else "fenced-evidence"
    line = 3 if fence == "unclosed" else 6
    assert f"{page}:{line}: {kind}: " in out.out + out.err, out
    assert cli_main(["place", str(folder), "--wiki", str(wiki)]) == 0
    said = capsys.readouterr().err
    assert f"not placed (left as it was): {page}:{line}: " in said and "`checkin place`" in said, said


# --- the seeded wiki, a fresh clone's committed wiki ------------------------------------------------

def test_finding_a_seeded_wiki_holds_only_the_pages_of_the_experiment_checked_in(demo_logs: Path, tmp_path: Path,
                                                                                capsys) -> None:
    """Finding: a first nightly in a new folder seeded the wiki with every demo page, including the
    pick-and-place example's page whose blocks this check-in never places: the nightly's own
    wiki-check passed, a standalone ``checkin wiki-check`` right after failed ("never placed"). The
    seed now holds the experiment's pages (and those they link to, other experiments' blocks
    taken out): the standalone wiki-check right after passes."""
    project = tmp_path / "project"
    project.mkdir()
    code = cli_main(["nightly", "--project", str(project), "--logs", str(demo_logs), "--date", "2026-12-14", "--jobs", "1",
                     "--no-pdf"])
    out = capsys.readouterr().out
    assert code == 0 and "wiki-check: OK" in out, out
    wiki = project / "wiki"
    assert not (wiki / "pickplace.md").exists() and (wiki / "onset_footgun.md").is_file()
    assert cli_main(["wiki-check", "--project", str(project)]) == 0, capsys.readouterr()
    assert capsys.readouterr().out.strip().splitlines()[-1] == "wiki-check: OK"


def test_a_pickplace_seed_keeps_the_pages_it_links_without_their_foreign_blocks(tmp_path: Path) -> None:
    """The other demo's seed: its page and the concept pages it links to (their demo_inspection
    blocks taken out, their prose kept), so no link is broken and no block stays unplaced."""
    from analysis.cli.demo import seed_wiki
    from analysis.report.evidence import parse_page
    from analysis.report.wiki_check import check_wiki
    from analysis.resources import DEMO_WIKI

    seed_wiki(tmp_path / "wiki", "demo_pickplace")
    pages = {p.name: p.read_text() for p in (tmp_path / "wiki").glob("*.md")}
    assert "pickplace.md" in pages and "onset_footgun.md" in pages
    blocks = {name: parse_page(Path(name), text) for name, text in pages.items()}
    assert {b.experiment for bs in blocks.values() for b in bs} == {"demo_pickplace"}
    shipped = (DEMO_WIKI / "onset_footgun.md").read_text()
    assert pages["onset_footgun.md"].splitlines()[:20] == shipped.splitlines()[:20]  # its prose, as shipped
    assert {p.kind for p in check_wiki(tmp_path / "wiki")} == {"unplaced"}  # only pickplace's own, until it runs


def test_finding_a_fresh_clones_committed_wiki_passes_wiki_check_after_the_first_nightly(
        demo_logs: Path, tmp_path: Path, capsys) -> None:
    """Finding (a fresh clone): the committed wiki names check-in folders of another machine (the
    pick-and-place blocks, which the demo's nightly never places), so ``checkin wiki-check`` after
    the first ``./nightly.sh`` failed. Evidence whose experiment has no check-in on this machine
    cannot be checked here: a note says so and the check passes; a missing check-in of an
    experiment this machine checks in still fails."""
    project = tmp_path / "clone"
    project.mkdir()
    shutil.copytree(REPO_ROOT / "wiki", project / "wiki", ignore=shutil.ignore_patterns(".lock"))
    code = cli_main(["nightly", "--project", str(project), "--logs", str(demo_logs), "--date", "2026-12-14", "--jobs", "1",
                     "--no-pdf"])
    assert code == 0, capsys.readouterr()
    capsys.readouterr()
    assert cli_main(["wiki-check", "--project", str(project)]) == 0
    out = capsys.readouterr().out.splitlines()
    notes = [line for line in out if line.startswith("note: ")]
    assert notes and all("pickplace.md" in n and "not-checked" in n and "demo_pickplace" in n for n in notes), out
    assert out[-1] == f"wiki-check: OK ({len(notes)} note(s) above)"
    # a check-in of demo_pickplace on this machine makes the same blocks checkable again: then they fail
    root = project / "logs" / "logs_Dec14_26"
    (root / "demo_pickplace" / "run" / "checkin_AM0101").mkdir(parents=True)
    shutil.copy(next((root / "demo_inspection" / "run").glob("checkin_*/manifest.json")),
                root / "demo_pickplace" / "run" / "checkin_AM0101" / "manifest.json")
    assert cli_main(["wiki-check", "--project", str(project)]) == 1
    assert "missing-checkin" in capsys.readouterr().out
