"""Hostile and unlucky inputs, round three (issue 25): the reader's findings.

Each test names its finding and fails on the ingest before the fix (checked against 1c1e135).
The peak RSS and time of each file at full size through ``checkin info`` are measured by the
heavy ``test_schema_bounds_at_full_size`` (RELIABILITY.md, "Hostile logs").
"""
from __future__ import annotations

import json
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from analysis.ingest import IngestError, Limits, open_log
from analysis.ingest.limits import DEFAULT_LIMITS
from analysis.ingest.ros2msg import MAX_NESTING
from tests.ingest.test_hostile import _measure

SEP = "=" * 80


def chain_schema(k: int) -> str:
    """T0 holds a T1, which holds a T2 ... T<k> holds one float64: k levels of nesting."""
    parts = ["deep/T1 a\n"]
    parts += [f"{SEP}\nMSG: deep/T{i}\ndeep/T{i + 1} a\n" for i in range(1, k)]
    parts.append(f"{SEP}\nMSG: deep/T{k}\nfloat64 x\n")
    return "".join(parts)


def write_chain_log(path: Path, k: int) -> Path:
    """/deep of ``chain_schema(k)`` (one message, x = 2.5) beside an ordinary /ok channel."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("deep/msg/T0", "ros2msg", chain_schema(k).encode())
        deep = w.register_channel("/deep", "cdr", sid)
        w.add_message(deep, log_time=1, data=b"\x00\x01\x00\x00" + struct.pack("<d", 2.5), publish_time=1)
        ok = w.register_channel("/ok", "cdr", w.register_schema("t/msg/F", "ros2msg", b"float64 v\n"))
        for i in range(10):
            w.add_message(ok, log_time=10 + i, data=b"\x00\x01\x00\x00" + struct.pack("<d", i * 0.5), publish_time=10 + i)
        w.finish()
    return path


def write_distinct_schemas(path: Path, n: int, fields: int = 1, string: bool = False) -> Path:
    """``n`` channels /c<i>, each with a schema of its own (``fields`` float64 values i + j, and a
    string when ``string``: the compiled general decoder), one message each."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        for i in range(n):
            text = "".join(f"float64 f{j}\n" for j in range(fields)) + ("string s\n" if string else "")
            sid = w.register_schema(f"p{i}/msg/T", "ros2msg", text.encode())
            cid = w.register_channel(f"/c{i}", "cdr", sid)
            payload = struct.pack(f"<{fields}d", *(i + j for j in range(fields))) + (struct.pack("<I", 2) + b"s\0" if string else b"")
            w.add_message(cid, log_time=i, data=b"\x00\x01\x00\x00" + payload, publish_time=i)
        w.finish()
    return path


# --- schema nesting depth -------------------------------------------------------------------

def test_finding_schema_nested_1000_deep_is_one_line_not_a_recursion_error(tmp_path: Path, capsys) -> None:
    """Finding: a ros2msg schema whose nested types chain ~1,000 deep killed ``info``, ``init``
    and ``run`` with a RecursionError traceback (the size check walked recursively without a
    depth bound). The walk is iterative now and the depth bounded: that channel is refused in
    one line naming the file, the topic and the bound; the other channel decodes."""
    from analysis.cli import main

    p = write_chain_log(tmp_path / "deep.mcap", 1000)
    log = open_log(p)
    t0 = time.perf_counter()
    with pytest.raises(IngestError) as ei:
        log.arrays("/deep")
    assert time.perf_counter() - t0 < 1.0
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"{p}: channel /deep: ") and f"more than {MAX_NESTING} levels" in msg
    np.testing.assert_array_equal(log.arrays("/ok")["v"], np.arange(10) * 0.5)
    assert set(log.read()) == {"/ok"}
    assert main(["info", "--json", str(p)]) == 0
    chans = {c["topic"]: c for c in json.loads(capsys.readouterr().out)["channels"]}
    assert chans["/deep"]["decoded"] is False and f"more than {MAX_NESTING} levels" in chans["/deep"]["error"]
    assert chans["/ok"]["decoded"] is True


def test_schema_nested_at_the_bound_decodes_exactly(tmp_path: Path) -> None:
    """32 levels of nesting (T0 ... T32) is legal and decodes to the value written; 33 is refused."""
    a = open_log(write_chain_log(tmp_path / "ok.mcap", MAX_NESTING)).arrays("/deep")
    assert list(a) == ["log_time_ns", "a." * MAX_NESTING + "x"] and a["a." * MAX_NESTING + "x"].tolist() == [2.5]
    with pytest.raises(IngestError, match=f"more than {MAX_NESTING} levels"):
        open_log(write_chain_log(tmp_path / "over.mcap", MAX_NESTING + 1)).arrays("/deep")


def test_a_nested_type_met_first_by_a_short_path_still_counts_its_deep_place(tmp_path: Path) -> None:
    """The depth check memoises per type: a type reached first near the top and later at the
    bottom of a chain is counted at its deepest place (a short-cut does not hide the depth)."""
    k = MAX_NESTING
    text = chain_schema(k).replace("deep/T1 a\n", f"deep/T1 a\ndeep/T{k} shortcut\n", 1)  # T<k> at depth 1 too
    over = chain_schema(k + 1).replace("deep/T1 a\n", f"deep/T1 a\ndeep/T{k + 1} shortcut\n", 1)
    for name, schema, ok in (("ok", text, True), ("over", over, False)):
        p = tmp_path / f"{name}.mcap"
        with open(p, "wb") as fh:
            w = Writer(fh)
            w.start()
            cid = w.register_channel("/deep", "cdr", w.register_schema("deep/msg/T0", "ros2msg", schema.encode()))
            w.add_message(cid, log_time=1, data=b"\x00\x01\x00\x00" + struct.pack("<dd", 1.0, 2.0), publish_time=1)
            w.finish()
        if ok:
            assert open_log(p).arrays("/deep")["shortcut.x"].tolist() == [2.0]
        else:
            with pytest.raises(IngestError, match=f"more than {MAX_NESTING} levels"):
                open_log(p).arrays("/deep")


def test_a_type_containing_itself_is_refused_by_name(tmp_path: Path) -> None:
    """A cycle (T1 holds a T2 that holds a T1) is named, not walked until a bound stops it."""
    text = f"deep/T1 a\n{SEP}\nMSG: deep/T1\ndeep/T2 b\n{SEP}\nMSG: deep/T2\ndeep/T1 c\n"
    p = tmp_path / "cycle.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel("/c", "cdr", w.register_schema("deep/msg/T0", "ros2msg", text.encode()))
        w.add_message(cid, log_time=1, data=b"\x00\x01\x00\x00", publish_time=1)
        w.finish()
    with pytest.raises(IngestError, match=r"type deep/T1 contains itself"):
        open_log(p).arrays("/c")


# --- distinct schemas per file --------------------------------------------------------------

def test_finding_65535_distinct_schemas_are_bounded_by_the_files_decoder_budget(tmp_path: Path) -> None:
    """Finding: 65,535 channels each with its own small schema made ``info`` compile one decoder
    per schema with no per-file bound (~40 s and 1.7 GiB at 20 fields each; ``init`` > 300 s).
    The decoders one file may build are bounded (``Limits.max_decoders``): past it a channel is
    refused in one line naming the bound, the channels decoded so far decode exactly. (Here with
    the bound at 40 over 60 schemas; 65,535 at the default bound in the heavy measurement.)"""
    p = write_distinct_schemas(tmp_path / "many.mcap", 60, fields=3, string=True)
    log = open_log(p, limits=Limits(max_decoders=40))
    got = log.read_each()  # every channel with a decoder (as ``info`` asks)
    assert sorted(got, key=lambda t: int(t[2:])) == [f"/c{i}" for i in range(40)]
    for i in range(40):
        assert got[f"/c{i}"]["f2"].tolist() == [i + 2.0] and got[f"/c{i}"]["s"].tolist() == ["s"]
    with pytest.raises(IngestError) as ei:
        log.arrays("/c45")
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"{p}: channel /c45: ") and "more than 40 decoders" in msg
    assert "Limits.max_decoders" in msg
    assert log.arrays("/c7")["f0"].tolist() == [7.0]  # a decoder built before the bound stays


def test_the_decoder_budget_counts_fields(tmp_path: Path) -> None:
    """``Limits.max_decoder_fields``: the fields of one file's decoders together (a file of a few
    schemas near the 10,000-field bound each costs as much as thousands of small ones)."""
    p = write_distinct_schemas(tmp_path / "wide.mcap", 10, fields=20)
    log = open_log(p, limits=Limits(max_decoder_fields=100))
    assert [log.arrays(f"/c{i}")["f19"].tolist() for i in range(5)] == [[i + 19.0] for i in range(5)]
    with pytest.raises(IngestError, match=r"more than 100 fields together \(5 decoders built so far; "
                                          r"Limits.max_decoder_fields\)"):
        log.arrays("/c5")


def test_decoders_are_built_only_for_the_channels_asked_for(tmp_path: Path) -> None:
    """A template reads a few channels of a file of many schemas: only their decoders are built,
    so the budget is never near for it (and a decoder shared by channels of one schema counts once)."""
    p = write_distinct_schemas(tmp_path / "many.mcap", 300)
    log = open_log(p)
    assert log.read(["/c3", "/c299"])["/c299"]["f0"].tolist() == [299.0]
    log.fields("/c3")
    assert log._budget.decoders == 2  # noqa: SLF001 - the budget is what this test is about
    assert DEFAULT_LIMITS.max_decoders >= 4096 and DEFAULT_LIMITS.max_decoder_fields >= 200_000


# --- the column cache -------------------------------------------------------------------------

def _schemaless_json_log(path: Path) -> Path:
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel("/diag", "json", 0)
        for i in range(20):
            w.add_message(cid, log_time=i, data=json.dumps({"a": i, "b": 10 * i}).encode(), publish_time=i)
        w.finish()
    return path


def test_finding_schemaless_json_cache_entry_holds_what_its_key_says(tmp_path: Path) -> None:
    """Finding: a schemaless JSON channel was cached under a key that said "all fields" while
    only the fields asked for were stored: after the template gained a signal on another field
    of the same topic, the next run failed ("topic has no field 'b'"); ``--no-cache`` worked.
    The entry now holds every field, so either field reads back from it exactly."""
    p = _schemaless_json_log(tmp_path / "diag.mcap")
    cache = tmp_path / "cache"
    first = open_log(p, cache_dir=cache)
    assert first.arrays("/diag", ["a"])["a"].tolist() == list(range(20)) and first.cache_stats["writes"] == 1
    second = open_log(p, cache_dir=cache)
    got = second.arrays("/diag", ["b"])
    assert set(got) == {"log_time_ns", "b"} and got["b"].tolist() == [10 * i for i in range(20)]
    assert second.cache_stats["hits"] == 1  # from the entry the first read wrote
    with pytest.raises(IngestError, match="no field 'c'"):
        second.arrays("/diag", ["c"])
    assert open_log(p, cache_dir=False).arrays("/diag", ["a", "b"])["b"].tolist() == got["b"].tolist()


# --- the measurement (RELIABILITY.md) ---------------------------------------------------------

@pytest.mark.heavy
def test_schema_bounds_at_full_size(tmp_path: Path, capsys) -> None:
    """The issue's files at full size and each bound at its limit, through ``checkin info --json``
    (every channel decoded) in a fresh process: one line per refused channel, no traceback,
    peak RSS < 1 GiB and wall time < 20 s."""
    files = {
        "schema chain 1,000 deep": write_chain_log(tmp_path / "deep.mcap", 1000),
        "65,535 distinct schemas of 20 fields + a string": write_distinct_schemas(tmp_path / "s65k.mcap", 65535, 20, True),
        "4,096 distinct schemas of 48 fields (max_decoders, max_decoder_fields)":
            write_distinct_schemas(tmp_path / "s4k.mcap", 4096, 47, True),
        "20 schemas of 9,999 fields (max_decoder_fields)": write_distinct_schemas(tmp_path / "s20.mcap", 21, 9999, True),
    }
    rows = []
    for name, path in files.items():
        rc, rss, wall, err = _measure(["info", "--json", str(path)])
        assert rc == 0 and "Traceback" not in err, (name, err)
        rows.append((name, path.stat().st_size, rss, wall))
    with capsys.disabled():
        print("\n| file | size on disk | peak RSS MiB | wall s |")
        for name, size, rss, wall in rows:
            print(f"| {name} | {size:,} | {rss:.0f} | {wall:.2f} |")
    for name, _, rss, wall in rows:
        assert rss < 1024 and wall < 20.0, (name, rss, wall)

