"""Hostile and unlucky inputs, round three (issue 25): the findings of the check-in.

Each test names its finding and fails on the code before its fix (checked against 1c1e135).
The reader's findings are tests/ingest/test_hostile_round3.py.
"""
from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.resources import DEMO_TEMPLATE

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
