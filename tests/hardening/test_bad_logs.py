"""Bad logs through the whole check-in: a clear reason, the other runs complete, nothing lost.

Two levels (issue 6):

- **Property sweep.** A demo log rewritten with small chunks (~40 of them) is cut and flipped
  at random places. For every case the ingest gives no traceback, never invents a message,
  recovers every message of every chunk that ends before the damage, and reports damage
  whenever something is missing. The expected messages come from an independent reader of
  the intact file (mcap's StreamReader + ``breakup_chunk``, chunk by chunk, and
  mcap-ros2-support's decoder for the values). A few dozen of the same cases then go through
  :func:`analysis.checkin.runwork.process_run` (the whole per-run check-in).
- **Named cases.** One log per kind of bad input of the issue (truncated, bit flip in a chunk
  and in the summary, a chunk index past the end, a schema that does not parse, a channel with
  no messages, out-of-order and duplicate log times, NaN/inf, none of the template's topics)
  beside intact runs in one :func:`run_checkin`: the intact runs give the same metrics as
  alone, each bad run is marked in runs.json, the terminal table and the LaTeX report with its
  reason, and what was skipped is counted.
"""
from __future__ import annotations

import json
import math
import shutil
import struct
import warnings
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from analysis.checkin.orchestrator import DEMO_TEMPLATE, run_checkin, summary_table
from analysis.checkin.runwork import process_run
from analysis.checkin.template import load_template
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.errors import CheckinError
from analysis.ingest import DamageWarning, open_log

VARIANTS = ("incumbent", "low_onset")
CLOCK = "/breve/state"
WITNESS = "/breve/witness"
#: chunk size of the rewritten logs: ~40 chunks for a 60 s pass at 25 Hz
CHUNK = 32 * 1024
#: byte offset of s_min_j in a Witness CDR payload: 4 (encapsulation) + 8 (stamp)
S_MIN_J_AT = 12


# --- logs ------------------------------------------------------------------------------

Msg = tuple[int, int, int, bytes]  # channel id, log time, publish time, data


def rewrite(src: Path, dst: Path, *, chunk_size: int = CHUNK,
            messages: Callable[[list[Msg], dict[int, str]], Iterable[Msg]] | None = None,
            schema_text: dict[str, bytes] | None = None, topic_names: dict[str, str] | None = None) -> Path:
    """Copy ``src`` through mcap's reader and writer, optionally changing what it holds.

    Args:
        chunk_size: the writer's chunk size (small: many chunks to damage).
        messages: ``(messages in file order, {channel id: topic}) -> messages to write``.
        schema_text: replacement schema data, by schema name.
        topic_names: renamed topics (old -> new).
    """
    with open(src, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        msgs = [(m.channel_id, m.log_time, m.publish_time, m.data) for _, _, m in reader.iter_messages(log_time_order=False)]
        meta = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        atts = [(a.name, a.media_type, a.log_time, a.create_time, a.data) for a in reader.iter_attachments()]
    topics = {cid: ch.topic for cid, ch in summary.channels.items()}
    if messages is not None:
        msgs = list(messages(msgs, topics))
    with open(dst, "wb") as out:
        w = Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="bad-log test")
        sids = {sid: w.register_schema(s.name, s.encoding, (schema_text or {}).get(s.name, s.data))
                for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel((topic_names or {}).get(ch.topic, ch.topic), ch.message_encoding,
                                        sids[ch.schema_id], ch.metadata)
                for cid, ch in summary.channels.items()}
        seq: Counter = Counter()
        for cid, t, pt, data in msgs:
            w.add_message(cids[cid], log_time=t, data=data, publish_time=pt, sequence=seq[cid])
            seq[cid] += 1
        for name, md in meta:
            w.add_metadata(name, md)
        for name, media, lt, ct, data in atts:
            w.add_attachment(create_time=ct, log_time=lt, name=name, media_type=media, data=data)
        w.finish()
    return dst


@dataclass
class RefChunk:
    """One chunk of the intact file as mcap's stream reader sees it."""

    start: int              # offset of the Chunk record
    end: int                # first byte after the Chunk record
    messages: Counter       # (topic, log_time) -> count


@dataclass
class Reference:
    """The intact file, read independently of analysis.ingest."""

    path: Path
    size: int
    chunks: list[RefChunk]
    total: Counter                  # (topic, log_time) -> count over the whole file
    s_min_j: dict[int, float]       # witness log time -> s_min_j (mcap-ros2-support decoder)

    def expected_before(self, offset: int) -> Counter:
        """Messages of every chunk whose record ends at or before ``offset``."""
        out: Counter = Counter()
        for c in self.chunks:
            if c.end <= offset:
                out.update(c.messages)
        return out

    def expected_outside(self, lo: int, hi: int) -> Counter:
        """Messages of every chunk that does not overlap bytes [lo, hi)."""
        out: Counter = Counter()
        for c in self.chunks:
            if c.end <= lo or c.start >= hi:
                out.update(c.messages)
        return out


def reference(path: Path) -> Reference:
    from mcap_ros2.decoder import DecoderFactory

    chunks: list[RefChunk] = []
    channels: dict[int, str] = {}
    with open(path, "rb") as fh:
        pos = 8
        fh.seek(8)
        for rec in StreamReader(fh, skip_magic=True, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                inner = breakup_chunk(rec)
                for r in inner:
                    if hasattr(r, "topic") and hasattr(r, "message_encoding"):
                        channels[r.id] = r.topic
                msgs = Counter((channels[m.channel_id], m.log_time) for m in inner if isinstance(m, Message))
                chunks.append(RefChunk(start=-1, end=-1, messages=msgs))
    # offsets from the summary's chunk indexes (same order as in the file)
    with open(path, "rb") as fh:
        idx = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(idx) == len(chunks)
    for c, ci in zip(chunks, idx):
        c.start, c.end = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
        assert sum(c.messages.values()) > 0
    del pos
    total: Counter = Counter()
    for c in chunks:
        total.update(c.messages)
    s_min_j: dict[int, float] = {}
    with open(path, "rb") as fh:
        for _, _, msg, ros in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[WITNESS]):
            s_min_j[msg.log_time] = float(ros.s_min_j)
    return Reference(path=path, size=path.stat().st_size, chunks=chunks, total=total, s_min_j=s_min_j)


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bad_logs_demo")
    simulate_campaign(DEFAULT_CAMPAIGN, out, rate=25.0, variants=list(VARIANTS), jobs=1, progress=False)
    return out


@pytest.fixture(scope="module")
def ref(demo_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Reference:
    small = rewrite(demo_dir / "low_onset.mcap", tmp_path_factory.mktemp("bad_logs_small") / "low_onset.mcap")
    r = reference(small)
    assert len(r.chunks) >= 20, "the rewritten log should have many chunks to damage"
    return r


# --- the property sweep ----------------------------------------------------------------

@dataclass
class Case:
    kind: str       # cut | flip | smash
    offset: int     # where the damage starts
    length: int     # bytes damaged (cut: to the end)
    data: bytes


def cases(src: bytes, seed: int, count: int) -> Iterable[Case]:
    """Random cuts (anywhere after the magic), 1-3 bit flips in one place, 16 random bytes."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        kind = ("cut", "flip", "smash")[int(rng.integers(3))]
        if kind == "cut":
            at = int(rng.integers(8, len(src)))
            yield Case("cut", at, len(src) - at, src[:at])
        elif kind == "flip":
            at = int(rng.integers(8, len(src) - 4))
            d = bytearray(src)
            n = int(rng.integers(1, 4))
            for k in range(n):
                d[at + k] ^= 1 << int(rng.integers(8))
            yield Case("flip", at, n, bytes(d))
        else:
            at = int(rng.integers(8, len(src) - 16))
            d = bytearray(src)
            d[at:at + 16] = rng.bytes(16)
            yield Case("smash", at, 16, bytes(d))


@dataclass
class Outcome:
    recovered: int
    expected: int
    beyond: int          # messages recovered from chunks after the damage
    damaged: bool
    rejected: bool       # IngestError at open (not an MCAP file any more)


def check_ingest(ref: Reference, case: Case, path: Path) -> Outcome:
    """The per-case property at the ingest level (see the module docstring)."""
    path.write_bytes(case.data)
    want = ref.expected_before(case.offset)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DamageWarning)
        try:
            log = open_log(path, cache_dir=False)
        except CheckinError as err:
            msg = str(err)
            assert str(path) in msg and "\n" not in msg, msg
            # only a file whose first chunk is gone can be rejected outright
            assert sum(want.values()) == 0, f"{case.kind}@{case.offset}: rejected ({msg}) but {sum(want.values())} messages precede the damage"
            return Outcome(0, 0, 0, True, True)
        got: Counter = Counter()
        witness: dict[str, np.ndarray] | None = None
        failed_topics: list[str] = []
        for topic in log.topics:
            try:
                a = log.arrays(topic)
            except CheckinError as err:
                assert str(path) in str(err) and "\n" not in str(err)
                failed_topics.append(topic)
                continue
            got.update((topic, int(t)) for t in a["log_time_ns"])
            if topic == WITNESS:
                witness = a
    where = f"{case.kind}@{case.offset}+{case.length}"
    # nothing invented: every recovered message is one of the original's
    extra = got - ref.total
    assert not extra, f"{where}: messages not in the original: {list(extra.items())[:3]}"
    # every message of every chunk before the damage (a channel that no longer decodes is reported)
    missing = want - got
    missing = Counter({k: v for k, v in missing.items() if k[0] not in failed_topics})
    assert not missing, f"{where}: {sum(missing.values())} messages before the damage lost, e.g. {list(missing)[:3]}"
    # recovered values are the original's
    if witness is not None and len(witness["log_time_ns"]):
        orig = np.array([ref.s_min_j[int(t)] for t in witness["log_time_ns"]])
        np.testing.assert_array_equal(witness["s_min_j"], orig, err_msg=where)
    # a loss is never silent
    lost = sum((ref.total - got).values())
    if lost:
        assert log.damage or failed_topics, f"{where}: {lost} messages missing and no damage reported"
    beyond = sum((got - want).values())
    return Outcome(sum(got.values()), sum(want.values()), beyond, bool(log.damage), False)


def _sweep(ref: Reference, tmp_path: Path, seed: int, count: int) -> list[Outcome]:
    src = ref.path.read_bytes()
    return [check_ingest(ref, c, tmp_path / "case.mcap") for c in cases(src, seed, count)]


def test_random_damage_recovers_everything_before_it(ref: Reference, tmp_path: Path) -> None:
    outs = _sweep(ref, tmp_path, seed=6, count=200)
    assert sum(o.damaged for o in outs) >= 160  # nearly every mutation is found (a few hit padding)
    total = sum(ref.total.values())
    # flips and smashes inside one chunk lose about that chunk, not the rest of the file
    assert np.median([o.recovered for o in outs]) > 0.5 * total


@pytest.mark.heavy
def test_random_damage_sweep_heavy(ref: Reference, tmp_path: Path) -> None:
    _sweep(ref, tmp_path, seed=606, count=3000)


def test_cut_inside_the_message_indexes_keeps_the_whole_chunk(ref: Reference, tmp_path: Path) -> None:
    """Regression: a file cut between (or inside) the MessageIndex records after a complete
    chunk kept the chunk with only the channels whose indexes survived; the others' messages
    were dropped without a count. The chunk is now parsed whenever its indexes stop short."""
    c = ref.chunks[len(ref.chunks) // 2]
    data = ref.path.read_bytes()
    # the first MessageIndex record after the chunk: opcode 0x07, then its length
    assert data[c.end] == 0x07
    mi_len = struct.unpack_from("<Q", data, c.end + 1)[0]
    for cut in (c.end + 9 + mi_len + 5, c.end + 9 + mi_len):  # inside the second index; between two
        out = check_ingest(ref, Case("cut", cut, len(data) - cut, data[:cut]), tmp_path / "cut.mcap")
        assert out.recovered == out.expected == sum(ref.expected_before(c.end).values())
