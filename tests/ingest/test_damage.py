"""Truncated and corrupted logs: exact recovered counts and values, clear damage reports."""
from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from analysis.ingest import DamageWarning, open_log
from analysis.ingest.errors import IngestError


def _chunks(path: Path) -> list:
    with open(path, "rb") as fh:
        s = make_reader(fh).get_summary()
    return sorted(s.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _expected(times_lo: int | None = None, times_hi: int | None = None, n: int = 2000) -> np.ndarray:
    """Indices of /counter messages whose log time lies in [lo, hi] (all written at 1 kHz)."""
    t = 1_000_000_000 + np.arange(n) * 1_000_000
    keep = np.ones(n, bool)
    if times_lo is not None:
        keep &= t >= times_lo
    if times_hi is not None:
        keep &= t <= times_hi
    return np.flatnonzero(keep)


def test_intact_log_has_no_damage(counter_log: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = open_log(counter_log, cache_dir=False)
        a = log.arrays("/counter")
    assert log.damage == []
    np.testing.assert_array_equal(a["index"], np.arange(2000))
    np.testing.assert_array_equal(a["value"], np.arange(2000) * 0.5)
    assert log._scan.used_summary


@pytest.mark.parametrize("k", [1, 3])
def test_truncated_inside_chunk_k_recovers_all_earlier_chunks(counter_log: Path, tmp_path: Path, k: int) -> None:
    chunks = _chunks(counter_log)
    assert len(chunks) > k + 1
    cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(counter_log.read_bytes()[:cut])
    with pytest.warns(DamageWarning, match="ends at byte"):
        log = open_log(bad, cache_dir=False)
    a = log.arrays("/counter")
    want = _expected(times_hi=chunks[k].message_start_time - 1)
    np.testing.assert_array_equal(a["index"], want)
    np.testing.assert_array_equal(a["value"], want * 0.5)
    np.testing.assert_array_equal(a["log_time_ns"], 1_000_000_000 + want * 1_000_000)
    trunc = [d for d in log.damage if d.kind == "truncated"]
    assert len(trunc) == 1 and trunc[0].offset == chunks[k].chunk_start_offset
    assert f"file ends at byte {cut}" in trunc[0].detail
    assert trunc[0].first_ns == chunks[k].message_start_time
    assert log.metadata == {}  # metadata was written after the data: lost with the tail
    assert {c.topic for c in log.channels} == {"/counter", "/slow"}


def test_truncated_mcap_reader_gives_nothing_we_give_everything(counter_log: Path, tmp_path: Path) -> None:
    """The motivating case: mcap's seeking reader yields no message from a footerless file."""
    chunks = _chunks(counter_log)
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(counter_log.read_bytes()[: chunks[-1].chunk_start_offset + 20])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DamageWarning)
        log = open_log(bad, cache_dir=False)
    n_before_last = len(_expected(times_hi=chunks[-1].message_start_time - 1))
    assert len(log.arrays("/counter")["index"]) == n_before_last > 0


@pytest.mark.parametrize("k", [0, 2])
def test_flipped_byte_in_chunk_k_loses_exactly_chunk_k(counter_log: Path, tmp_path: Path, k: int) -> None:
    chunks = _chunks(counter_log)
    c = chunks[k]
    data = bytearray(counter_log.read_bytes())
    pos = c.chunk_start_offset + c.chunk_length - 40  # inside the compressed records
    data[pos] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    log = open_log(bad, cache_dir=False)  # summary is intact: nothing decompressed yet
    with pytest.warns(DamageWarning):
        a = log.arrays("/counter")
    lost = _expected(c.message_start_time, c.message_end_time)
    keep = np.setdiff1d(np.arange(2000), lost)
    np.testing.assert_array_equal(a["index"], keep)
    dmg = [d for d in log.damage if d.kind == "chunk"]
    assert len(dmg) == 1
    d = dmg[0]
    assert d.offset == c.chunk_start_offset
    slow_lost = int(np.sum(lost % 10 == 0))
    assert d.count == len(lost) + slow_lost
    assert (d.first_ns, d.last_ns) == (c.message_start_time, c.message_end_time)
    assert set(d.topics) == ({"/counter", "/slow"} if slow_lost else {"/counter"})
    # the other topic still decodes everything outside that chunk
    slow = log.arrays("/slow")["index"]
    np.testing.assert_array_equal(slow, keep[keep % 10 == 0])


def test_flipped_byte_without_summary_uses_message_indexes_for_the_count(counter_log: Path, tmp_path: Path) -> None:
    chunks = _chunks(counter_log)
    c = chunks[1]
    data = bytearray(counter_log.read_bytes())
    data[c.chunk_start_offset + c.chunk_length - 40] ^= 0xFF
    end = chunks[-1].chunk_start_offset + chunks[-1].chunk_length  # drop summary and footer too
    bad = tmp_path / "flip_nosummary.mcap"
    bad.write_bytes(bytes(data[:end]))
    with pytest.warns(DamageWarning, match="no footer"):
        log = open_log(bad, cache_dir=False)
    lost = _expected(c.message_start_time, c.message_end_time)
    with pytest.warns(DamageWarning, match="does not decompress|CRC"):  # found when the chunk is read
        a = log.arrays("/counter")
    np.testing.assert_array_equal(a["index"], np.setdiff1d(_expected(times_hi=chunks[-1].message_end_time), lost))
    d = [x for x in log.damage if x.kind == "chunk"][0]
    assert d.count == len(lost) + int(np.sum(lost % 10 == 0))
    assert d.offset == c.chunk_start_offset


def test_bad_summary_crc_falls_back_to_linear_scan(counter_log: Path, tmp_path: Path) -> None:
    data = bytearray(counter_log.read_bytes())
    with open(counter_log, "rb") as fh:
        reader = make_reader(fh)
        reader.get_summary()
    # the summary starts after the last chunk's message indexes; flip a byte in the middle of it
    footer_at = len(data) - 8 - 29
    summary_start = int.from_bytes(data[footer_at + 9:footer_at + 17], "little")
    data[(summary_start + footer_at) // 2] ^= 0x55
    bad = tmp_path / "badsummary.mcap"
    bad.write_bytes(bytes(data))
    with pytest.warns(DamageWarning, match="summary"):
        log = open_log(bad, cache_dir=False)
    assert not log._scan.used_summary
    np.testing.assert_array_equal(log.arrays("/counter")["index"], np.arange(2000))
    assert log.metadata == {"breve_run": {"run_id": "r1", "targeting": "on"}}


def test_garbage_between_chunks_is_skipped_by_resync(counter_log: Path, tmp_path: Path) -> None:
    chunks = _chunks(counter_log)
    c = chunks[2]
    data = bytearray(counter_log.read_bytes())
    # smash the chunk's record header (opcode + length): the scanner must find chunk 3 again
    data[c.chunk_start_offset:c.chunk_start_offset + 9] = b"\xee" * 9
    end = chunks[-1].chunk_start_offset + chunks[-1].chunk_length
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(bytes(data[:end]))
    with pytest.warns(DamageWarning):
        log = open_log(bad, cache_dir=False)
    got = log.arrays("/counter")["index"]
    lost = _expected(c.message_start_time, c.message_end_time)
    np.testing.assert_array_equal(got, np.setdiff1d(_expected(times_hi=chunks[-1].message_end_time), lost))
    assert any(d.kind == "corrupt" and d.offset == c.chunk_start_offset for d in log.damage)


def test_unchunked_file_is_read(tmp_path: Path, helpers) -> None:
    from mcap.writer import Writer

    p = tmp_path / "flat.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh, use_chunking=False)
        w.start()
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", helpers.COUNTER_DEF.encode())
        ch = w.register_channel("/counter", "cdr", sid)
        for i in range(50):
            w.add_message(ch, log_time=i, data=helpers.counter_payload(i), publish_time=i)
        w.finish()
    log = open_log(p, cache_dir=False)
    assert log.damage == []
    np.testing.assert_array_equal(log.arrays("/counter")["index"], np.arange(50))


@pytest.mark.parametrize("content,what", [(b"", "empty"), (b"hello world, not mcap", "not an MCAP file")])
def test_not_mcap_is_one_clear_error(tmp_path: Path, content: bytes, what: str) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    with pytest.raises(IngestError, match=what) as ei:
        open_log(p, cache_dir=False)
    assert str(p) in str(ei.value) and "\n" not in str(ei.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(IngestError, match="no such file"):
        open_log(tmp_path / "nope.mcap")


def test_copy_is_equal(counter_log: Path, tmp_path: Path) -> None:
    """A byte copy decodes identically (guards against offset bookkeeping tied to the path)."""
    cp = tmp_path / "copy.mcap"
    shutil.copy(counter_log, cp)
    a = open_log(counter_log, cache_dir=False).arrays("/slow")
    b = open_log(cp, cache_dir=False).arrays("/slow")
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_wrong_message_index_is_repaired_from_the_chunk(counter_log: Path, tmp_path: Path) -> None:
    """Message indexes have no CRC: a corrupted offset must not duplicate or drop a message."""
    chunks = _chunks(counter_log)
    c = chunks[2]
    data = bytearray(counter_log.read_bytes())
    mi = c.message_index_offsets[1]  # /counter is channel 1
    # record: opcode, length u64, channel u16, records-length u32, then (log_time, offset) pairs
    first_off = data[mi + 15 + 8:mi + 15 + 16]
    data[mi + 15 + 16 + 8:mi + 15 + 32] = first_off  # entry 1 now points at entry 0's message
    bad = tmp_path / "badindex.mcap"
    bad.write_bytes(bytes(data))
    log = open_log(bad, cache_dir=False)
    with pytest.warns(DamageWarning, match="message index"):
        a = log.arrays("/counter")
    np.testing.assert_array_equal(a["index"], np.arange(2000))
    assert [d.kind for d in log.damage] == ["index"] and log.damage[0].offset == c.chunk_start_offset


@pytest.mark.parametrize("compression", ["none", "lz4"])
def test_other_compressions_and_their_damage(make_log, tmp_path: Path, compression: str) -> None:
    from mcap.writer import CompressionType

    comp = CompressionType.NONE if compression == "none" else CompressionType.LZ4
    p = make_log(f"{compression}.mcap", compression=comp)
    np.testing.assert_array_equal(open_log(p, cache_dir=False).arrays("/counter")["index"], np.arange(2000))
    chunks = _chunks(p)
    c = chunks[1]
    data = bytearray(p.read_bytes())
    data[c.chunk_start_offset + c.chunk_length - 40] ^= 0x01  # CRC catches it even uncompressed
    bad = tmp_path / f"bad_{compression}.mcap"
    bad.write_bytes(bytes(data))
    log = open_log(bad, cache_dir=False)
    with pytest.warns(DamageWarning):
        got = log.arrays("/counter")["index"]
    np.testing.assert_array_equal(got, np.setdiff1d(np.arange(2000), _expected(c.message_start_time, c.message_end_time)))


def test_cache_hit_keeps_the_damage_report(counter_log: Path, tmp_path: Path) -> None:
    chunks = _chunks(counter_log)
    data = bytearray(counter_log.read_bytes())
    data[chunks[0].chunk_start_offset + chunks[0].chunk_length - 40] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    cache = tmp_path / "cache"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DamageWarning)
        first = open_log(bad, cache_dir=cache, cache_fixed=True)
        a = first.arrays("/counter")
        second = open_log(bad, cache_dir=cache, cache_fixed=True)
        b = second.arrays("/counter")
    assert second.cache_stats["hits"] == 1
    np.testing.assert_array_equal(a["index"], b["index"])
    assert [d.to_dict() for d in second.damage] == [d.to_dict() for d in first.damage]
    assert second.damage[0].kind == "chunk"


def test_check_finds_chunk_damage_without_decoding(counter_log: Path, tmp_path: Path) -> None:
    chunks = _chunks(counter_log)
    data = bytearray(counter_log.read_bytes())
    data[chunks[3].chunk_start_offset + chunks[3].chunk_length - 40] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    log = open_log(bad, cache_dir=False)
    assert log.damage == []
    with pytest.warns(DamageWarning):
        dmg = log.check()
    assert [(d.kind, d.offset) for d in dmg] == [("chunk", chunks[3].chunk_start_offset)]


def test_chunk_index_past_the_end_falls_back_to_linear_scan(counter_log: Path, tmp_path: Path) -> None:
    """A summary that parses (CRC not set) but points a chunk past the data: not trusted."""
    import struct

    data = bytearray(counter_log.read_bytes())
    foot = len(data) - 8 - 29
    s_start = struct.unpack_from("<Q", data, foot + 9)[0]
    struct.pack_into("<I", data, foot + 9 + 16, 0)  # summary CRC 0 = not computed
    pos = s_start
    while pos < foot:  # find the first ChunkIndex record and push its chunk offset past the end
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x08:
            struct.pack_into("<Q", data, pos + 9 + 16, len(data) + 100)
            break
        pos += 9 + length
    bad = tmp_path / "badindex.mcap"
    bad.write_bytes(bytes(data))
    with pytest.warns(DamageWarning, match="past the data section"):
        log = open_log(bad, cache_dir=False)
    assert not log._scan.used_summary
    np.testing.assert_array_equal(log.arrays("/counter")["index"], np.arange(2000))


def test_two_channels_one_topic_are_merged_in_time_order(tmp_path: Path, helpers) -> None:
    from mcap.writer import Writer

    p = tmp_path / "two.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh, chunk_size=1024)
        w.start()
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", helpers.COUNTER_DEF.encode())
        a = w.register_channel("/counter", "cdr", sid)
        b = w.register_channel("/counter", "cdr", sid, metadata={"publisher": "second"})
        for i in range(300):
            w.add_message(a if i % 3 else b, log_time=i * 10, data=helpers.counter_payload(i), publish_time=0)
        w.finish()
    log = open_log(p, cache_dir=False)
    got = log.arrays("/counter")
    np.testing.assert_array_equal(got["index"], np.arange(300))
    np.testing.assert_array_equal(got["log_time_ns"], np.arange(300) * 10)
    np.testing.assert_array_equal(log.log_times("/counter"), np.arange(300) * 10)
