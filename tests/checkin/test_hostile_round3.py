"""Hostile and unlucky inputs, round three (issue 25): the findings of the check-in.

Each test names its finding and fails on the code before its fix (checked against 1c1e135).
The reader's findings are tests/ingest/test_hostile_round3.py.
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


@pytest.fixture()
def two_logs_copy(demo_logs: Path, tmp_path: Path) -> Path:
    sub = tmp_path / "logs"
    sub.mkdir()
    for v in ("incumbent", "low_onset"):
        shutil.copy(demo_logs / f"{v}.mcap", sub / f"{v}.mcap")
    return sub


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
