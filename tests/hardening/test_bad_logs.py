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

from analysis.checkin.runwork import process_run
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.errors import CheckinError
from analysis.ingest import DamageWarning, open_log
from analysis.resources import DEMO_TEMPLATE
from analysis.schema.template import load_template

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
            schema_text: dict[str, bytes] | None = None, topic_names: dict[str, str] | None = None,
            stable: bool = True, meta_update: dict[str, str] | None = None) -> Path:
    """Copy ``src`` through mcap's reader and writer, optionally changing what it holds.

    Args:
        chunk_size: the writer's chunk size (small: many chunks to damage).
        messages: ``(messages in file order, {channel id: topic}) -> messages to write``.
        schema_text: replacement schema data, by schema name.
        topic_names: renamed topics (old -> new).
        stable: replace the run metadata's ``tool_version`` and ``git_commit`` (which change
            with every commit and dirty tree) and the diagnostics' wall-clock step timings by
            fixed values, so a seed names the same damaged bytes on every run and machine.
        meta_update: entries replaced in the metadata records (e.g. ``variant``, ``run_id``).
    """
    with open(src, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        msgs = [(m.channel_id, m.log_time, m.publish_time, m.data) for _, _, m in reader.iter_messages(log_time_order=False)]
        meta = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        atts = [(a.name, a.media_type, a.log_time, a.create_time, a.data) for a in reader.iter_attachments()]
    if stable:
        meta = [(name, {**md, **{k: "fixed" for k in ("tool_version", "git_commit") if k in md}}) for name, md in meta]
    meta = [(name, {**md, **(meta_update or {})}) for name, md in meta]
    topics = {cid: ch.topic for cid, ch in summary.channels.items()}
    if stable:
        timed = {cid for cid, ch in summary.channels.items() if ch.message_encoding == "json"}
        msgs = [(cid, t, pt, _untimed(data) if cid in timed else data) for cid, t, pt, data in msgs]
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


def _untimed(data: bytes) -> bytes:
    """A JSON message with its ``*_ms`` timings zeroed (they are wall-clock, not simulated)."""
    rec = json.loads(data)
    return json.dumps({k: (0.0 if k.endswith("_ms") else v) for k, v in rec.items()}).encode()


@dataclass
class RefChunk:
    """One chunk of the intact file as mcap's stream reader sees it."""

    start: int              # offset of the Chunk record
    end: int                # first byte after the Chunk record
    messages: Counter       # (topic, log_time) -> count

    def messages_on(self, topic: str) -> int:
        return sum(n for (t, _), n in self.messages.items() if t == topic)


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
    for c, ci in zip(chunks, idx, strict=True):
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
    simulate_campaign(DEFAULT_CAMPAIGN, out, rate=25.0, seeds=1, variants=list(VARIANTS), jobs=1, progress=False)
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
    # a cut loses what follows it; a flip or smash at most the chunk(s) it hits
    want = ref.expected_before(case.offset) if case.kind == "cut" else ref.expected_outside(case.offset, case.offset + case.length)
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
    # a loss is never silent; what a flip or smash costs is counted exactly (a cut's tail cannot
    # be: the summary that counted it is gone, so the damage says where the file ends instead)
    lost = sum((ref.total - got).values())
    if lost:
        assert log.damage or failed_topics, f"{where}: {lost} messages missing and no damage reported"
        if case.kind == "cut":
            assert any(d.kind in ("truncated", "footer") for d in log.damage), where
        elif not failed_topics:
            counted = sum(d.count or 0 for d in log.damage)
            # exact, unless the damage also took the chunk's message indexes (then its time range is given)
            uncounted = [d for d in log.damage if d.kind in ("chunk", "corrupt") and d.count is None]
            assert counted == lost or (counted < lost and uncounted), \
                f"{where}: {lost} lost, damage counts {[d.to_dict() for d in log.damage]}"
            if counted < lost:
                assert all(d.first_ns is not None for d in uncounted if d.kind == "chunk"), where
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


# --- the same damage through the per-run check-in ----------------------------------------

@pytest.fixture(scope="module")
def intact_run(ref: Reference) -> dict:
    out = process_run(str(ref.path), template_path=str(DEMO_TEMPLATE)).to_dict()
    assert out["run"]["status"] == "ok", out["run"]["reasons"]
    assert out["run"]["samples"] == sum(n for (t, _), n in ref.total.items() if t == CLOCK)
    return out


def _values(out: dict) -> dict[str, float | None]:
    return {r["metric"]: r["value"] for r in out["records"]}


def check_run(ref: Reference, intact: dict, case: Case, path: Path) -> str:
    """One damaged log through :func:`process_run`: never raises, a record for every metric,
    the run marked with reasons whenever anything is missing, an ``ok`` run exactly the
    intact one."""
    path.write_bytes(case.data)
    where = f"{case.kind}@{case.offset}+{case.length}"
    out = process_run(str(path), template_path=str(DEMO_TEMPLATE)).to_dict()
    run = out["run"]
    assert run["status"] in ("ok", "damaged", "failed"), where
    assert [r["metric"] for r in out["records"]][:len(intact["records"])] == [r["metric"] for r in intact["records"]] \
        or run["status"] == "failed", f"{where}: records dropped"
    assert all("\n" not in r for r in run["reasons"]), where
    n_clock = sum(n for (t, _), n in ref.total.items() if t == CLOCK)
    if case.kind == "cut":
        want_clock = sum(n for (t, _), n in ref.expected_before(case.offset).items() if t == CLOCK)
    else:
        want_clock = sum(n for (t, _), n in ref.expected_outside(case.offset, case.offset + case.length).items() if t == CLOCK)
    if run["status"] == "failed":
        assert run["reasons"] and str(path) in " ".join(run["reasons"]), f"{where}: {run['reasons']}"
        assert all(r["value"] is None and r["status"] == "run failed" for r in out["records"]), where
        assert {r["metric"] for r in out["records"]} == set(load_template(DEMO_TEMPLATE).metrics), where
        return "failed"
    assert run["samples"] >= want_clock, f"{where}: {run['samples']} clock samples, {want_clock} precede the damage"
    if run["samples"] < n_clock:  # something the check-in needed is gone: said so, with what it cost
        assert run["status"] == "damaged" and run["damage"], f"{where}: {run['status']} {run['reasons']}"
        text = " ".join(run["reasons"])
        assert "damaged log" in text, where
        counted = sum(d["count"] or 0 for d in run["damage"])
        if counted:
            assert f"{counted} messages lost" in text, f"{where}: {text}"
        if case.kind == "cut":
            assert any(d["kind"] == "truncated" for d in run["damage"]) or "no footer" in text, where
        elif not counted:  # the damage took the count with it (chunk and its indexes): it says so
            assert "lost" in text or "skipped" in text, f"{where}: {text}"
    if run["status"] == "ok":
        assert run["damage"] == [] and _values(out) == _values(intact), f"{where}: ok but not the intact run"
    return run["status"]


def test_random_damage_through_the_per_run_check_in(ref: Reference, intact_run: dict, tmp_path: Path) -> None:
    src = ref.path.read_bytes()
    statuses = Counter(check_run(ref, intact_run, c, tmp_path / "case.mcap") for c in cases(src, seed=66, count=40))
    assert statuses["damaged"] >= 20, statuses


@pytest.mark.heavy
def test_random_damage_through_the_per_run_check_in_heavy(ref: Reference, intact_run: dict, tmp_path: Path) -> None:
    src = ref.path.read_bytes()
    for c in cases(src, seed=666, count=600):
        check_run(ref, intact_run, c, tmp_path / "case.mcap")


# --- named cases through the whole check-in ------------------------------------------------

def _chunk_indexes(path: Path) -> list:
    with open(path, "rb") as fh:
        return sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x5A
    path.write_bytes(bytes(data))


def _summary_start(data: bytes) -> int:
    footer = len(data) - 8 - 29
    return struct.unpack_from("<Q", data, footer + 9)[0]


def make_truncated(src: Path, dst: Path) -> None:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) * 3 // 5])


def make_chunk_flip(src: Path, dst: Path) -> None:
    shutil.copy(src, dst)
    c = _chunk_indexes(dst)[5]
    _flip(dst, c.chunk_start_offset + c.chunk_length // 2)


def make_summary_flip(src: Path, dst: Path) -> None:
    shutil.copy(src, dst)
    data = dst.read_bytes()
    _flip(dst, (_summary_start(data) + len(data) - 37) // 2)


def make_index_past_end(src: Path, dst: Path) -> None:
    """The first ChunkIndex points past the end of the file; the summary CRC is zeroed
    ("not computed") so the summary parses and only the pointer is wrong."""
    data = bytearray(src.read_bytes())
    footer = len(data) - 8 - 29
    pos = _summary_start(data)
    struct.pack_into("<I", data, footer + 9 + 16, 0)
    while pos < footer:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x08:
            struct.pack_into("<Q", data, pos + 9 + 16, len(data) + 4096)
            break
        pos += 9 + length
    dst.write_bytes(bytes(data))


def make_bad_schema(src: Path, dst: Path) -> None:
    rewrite(src, dst, schema_text={"breve_msgs/msg/Witness": b"float64[ s_min_j\n%%% not a .msg file {\n"})


def make_empty_channel(src: Path, dst: Path) -> None:
    rewrite(src, dst, messages=lambda msgs, topics: [m for m in msgs if topics[m[0]] != "/breve/ee"])


def make_out_of_order(src: Path, dst: Path) -> None:
    """Every block of 100 messages written in reverse: log times jump back 1300 times."""
    def shuffle(msgs: list[Msg], topics: dict[int, str]) -> list[Msg]:
        return [m for i in range(0, len(msgs), 100) for m in reversed(msgs[i:i + 100])]
    rewrite(src, dst, messages=shuffle)


DUP_EVERY = 50


def make_duplicates(src: Path, dst: Path) -> None:
    """Every 50th message of /breve/com and /breve/state written twice (same time, same data)."""
    def dup(msgs: list[Msg], topics: dict[int, str]) -> list[Msg]:
        out, seen = [], Counter()
        for m in msgs:
            out.append(m)
            if topics[m[0]] in ("/breve/com", CLOCK):
                seen[m[0]] += 1
                if seen[m[0]] % DUP_EVERY == 0:
                    out.append(m)
        return out
    rewrite(src, dst, messages=dup)


#: log times (s) of the witness messages whose s_min_j is made NaN (10) and +inf (5)
NAN_AT = [25.0 + 0.04 * k for k in range(10)]
INF_AT = [30.0 + 0.04 * k for k in range(5)]


def make_nan_inf(src: Path, dst: Path) -> None:
    bad = {round(t * 1e9): math.nan for t in NAN_AT} | {round(t * 1e9): math.inf for t in INF_AT}

    def patch(msgs: list[Msg], topics: dict[int, str]) -> list[Msg]:
        out = []
        for cid, t, pt, data in msgs:
            if topics[cid] == WITNESS and t in bad:
                data = data[:S_MIN_J_AT] + struct.pack("<d", bad[t]) + data[S_MIN_J_AT + 8:]
            out.append((cid, t, pt, data))
        return out
    rewrite(src, dst, messages=patch)


def make_no_topics(src: Path, dst: Path) -> None:
    with open(src, "rb") as fh:
        topics = [c.topic for c in make_reader(fh).get_summary().channels.values()]
    rewrite(src, dst, topic_names={t: t.replace("/breve/", "/other_robot/") for t in topics})


def make_empty_file(src: Path, dst: Path) -> None:
    dst.write_bytes(b"")


#: name -> (how to make it from an intact log, the status it must get): ``damaged`` for damaged
#: bytes only; an intact log whose signals lack something is ``ok``, said in its reasons, and
#: weighs on its metrics' coverage
BAD = {
    "truncated": (make_truncated, "damaged"),
    "chunk_flip": (make_chunk_flip, "damaged"),
    "summary_flip": (make_summary_flip, "damaged"),
    "index_past_end": (make_index_past_end, "damaged"),
    "bad_schema": (make_bad_schema, "failed"),
    "empty_channel": (make_empty_channel, "ok"),
    "out_of_order": (make_out_of_order, "ok"),
    "duplicates": (make_duplicates, "ok"),
    "nan_inf": (make_nan_inf, "ok"),
    "no_topics": (make_no_topics, "failed"),
    "empty_file": (make_empty_file, "failed"),
}

HAVE_TEX = shutil.which("latexmk") is not None and shutil.which("pdftotext") is not None


@dataclass
class Night:
    logs: Path
    checkin: Path
    runs: dict[str, dict]          # by variant
    records: list[dict]
    stdout: str
    stderr: str
    intact: dict[str, dict]        # process_run of each intact log alone
    src: Path                      # the intact log the bad ones were made from


@pytest.fixture(scope="module")
def night(demo_dir: Path, ref: Reference, tmp_path_factory: pytest.TempPathFactory) -> Night:
    """Two intact runs and one log per kind of bad input, checked in through the CLI."""
    import contextlib
    import io

    from analysis.cli import main as cli_main

    base = tmp_path_factory.mktemp("bad_night")
    logs = base / "logs"
    logs.mkdir()
    for v in VARIANTS:
        shutil.copy(demo_dir / f"{v}.mcap", logs / f"{v}.mcap")
    for name, (make, _) in BAD.items():
        tmp = rewrite(ref.path, base / f"{name}.src.mcap", meta_update={"variant": name, "run_id": name})
        # same chunks at the same offsets as the reference (the metadata record, written before
        # the last chunk, is longer: only that chunk moves)
        assert [c.chunk_start_offset for c in _chunk_indexes(tmp)][:-1] == [c.start for c in ref.chunks][:-1]
        make(tmp, logs / f"{name}.mcap")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli_main(["run", str(DEMO_TEMPLATE), "--logs", str(logs), "--out", str(base / "checkin"),
                         "--no-cache", "--jobs", "1"])
    assert code == 1, err.getvalue()[-2000:]  # written, and partial: some runs failed
    checkin = base / "checkin"
    runs = {r["variant"] if r["variant"] in VARIANTS else Path(r["log"]).stem: r
            for r in json.loads((checkin / "runs.json").read_text())["runs"]}
    intact = {v: process_run(str(demo_dir / f"{v}.mcap"), template_path=str(DEMO_TEMPLATE)).to_dict() for v in VARIANTS}
    return Night(logs, checkin, runs, json.loads((checkin / "metrics.json").read_text())["records"], out.getvalue(),
                 err.getvalue(), intact, ref.path)


def _metric(records: list[dict], run: str) -> dict[str, dict]:
    return {r["metric"]: r for r in records if r["run"] == run}


def test_every_bad_log_is_marked_with_its_reason_and_the_others_complete(night: Night) -> None:
    assert set(night.runs) == set(VARIANTS) | set(BAD)
    for v in VARIANTS:  # the intact runs: exactly what they give alone
        run = night.runs[v]
        assert run["status"] == "ok" and run["reasons"] == [], run["reasons"]
        assert {m: r["value"] for m, r in _metric(night.records, run["run"]).items()} == _values(night.intact[v])
    stderr_lines = [ln for ln in night.stderr.splitlines() if ln.startswith(("  run ", "checkin run: run "))]
    metrics = set(load_template(DEMO_TEMPLATE).metrics)
    for name, (_, status) in BAD.items():
        run = night.runs[name]
        assert run["status"] == status, (name, run["status"], run["reasons"])
        assert run["reasons"] and all(r and "\n" not in r for r in run["reasons"]), name
        recs = _metric(night.records, run["run"])
        assert metrics <= set(recs), f"{name}: metrics missing from metrics.json"
        if status == "failed":
            assert all(r["value"] is None for r in recs.values()), name
            assert str(night.logs / f"{name}.mcap") in run["reasons"][0], name
        # the terminal: one stderr line per damaged or failed run with its status and reasons (a
        # failed run's is the check-in's problem line, said once); an ok run's reasons are in
        # runs.json and the report, and what they cost its numbers is in their coverage
        line = [ln for ln in stderr_lines if f"({run['variant']})" in ln]
        if status == "ok":
            assert not line and f"{run['variant']} [" not in night.stdout, (name, line)
            continue
        said = f": {status}: " if status != "failed" else f"run {run['run']} ({run['variant']}) failed: "
        assert len(line) == 1 and said in line[0] and run["reasons"][0] in line[0], (name, line)
        assert f"{run['variant']} [{status}]" in night.stdout, name


def test_bad_logs_reasons_and_counts(night: Night, ref: Reference) -> None:
    """What each bad log costs, checked against the intact file read independently."""
    intact = _values(night.intact["low_onset"])
    n_clock = sum(n for (t, _), n in ref.total.items() if t == CLOCK)
    text = {n: " ".join(night.runs[n]["reasons"]) for n in BAD}
    vals = {n: {m: r["value"] for m, r in _metric(night.records, night.runs[n]["run"]).items()} for n in BAD}
    base_metrics = {m: intact[m] for m in load_template(DEMO_TEMPLATE).metrics}

    # truncated at 3/5 of the bytes: every chunk before the cut, and the cut named
    cut = (night.logs / "truncated.mcap").stat().st_size
    want = sum(n for (t, _), n in ref.expected_before(cut).items() if t == CLOCK)
    assert night.runs["truncated"]["samples"] == want and 0 < want < n_clock
    assert f"file ends at byte {cut}" in text["truncated"]
    # a bad chunk behind an intact summary: exactly its messages lost, and counted
    lost = sum(ref.chunks[5].messages.values())
    assert f"{lost} messages lost" in text["chunk_flip"] and "CRC" in text["chunk_flip"]
    assert night.runs["chunk_flip"]["samples"] == n_clock - ref.chunks[5].messages_on(CLOCK)
    # damage that costs nothing: marked, and the numbers are the intact ones
    for name, why in (("summary_flip", "fails its CRC"), ("index_past_end", "past the data section"),
                      ("out_of_order", "out of order"), ("duplicates", "repeat a log time")):
        assert why in text[name], (name, text[name])
        assert {m: vals[name][m] for m in base_metrics} == base_metrics, name
    assert f"{n_clock // DUP_EVERY} superseded" in text["duplicates"]
    # a schema that does not parse: the channel and the file named
    assert "/breve/witness" in text["bad_schema"] and "cannot parse" in text["bad_schema"]
    # a channel with no messages: its metrics are null, the others are the intact ones
    assert "topic /breve/ee: no messages" in text["empty_channel"]
    ee_stats = {"pe_p99", "pe_median", "pe_max", "reach_p99", "reach_max", "camera_angle_p99"}
    for m in base_metrics:
        if m in ee_stats:
            assert vals["empty_channel"][m] is None, m
        elif m != "coverage":  # (operational_s: the window's span, known without the EE)
            assert vals["empty_channel"][m] == intact[m], m
    # a fraction counts a NaN sample as not holding (reducers' rule): 0.0, every sample counted as NaN
    recs = _metric(night.records, night.runs["empty_channel"]["run"])
    cov = recs["coverage"]
    assert cov["value"] == 0.0 and cov["n_nonfinite"] == cov["n"] > 0 and cov["status"] == f"{cov['n']} non-finite samples"
    # ... and every metric of the empty topic's signals has coverage 0: low, left out of the headline
    for m in ee_stats | {"coverage"}:
        assert recs[m]["coverage"] == 0.0 and recs[m]["min_coverage"] == 0.95, m
    assert "empty_channel (0/1)" not in night.stdout and " - (0/1)" in night.stdout
    assert "no topic '/breve/state'" in text["no_topics"] and "is empty" in text["empty_file"]


def test_nan_and_inf_are_counted_and_skipped(night: Night, ref: Reference) -> None:
    """s_min_j made NaN at 10 and +inf at 5 log times: the run says 15, each s_min_J metric
    counts 15 non-finite samples, and the minimum is the intact minimum over the other
    samples (phase and s_min_j decoded independently with mcap-ros2-support)."""
    from mcap_ros2.decoder import DecoderFactory

    run = night.runs["nan_inf"]
    assert "signal s_min_J: 15 clock samples hold NaN or infinite" in " ".join(run["reasons"])
    recs = _metric(night.records, run["run"])
    for m in ("s_min_J_min", "s_min_J_frac_below", "s_min_J_longest_below_s"):
        assert recs[m]["n_nonfinite"] == 15 and recs[m]["status"] == "15 non-finite samples", recs[m]
    with open(ref.path, "rb") as fh:
        phase = [(msg.log_time, int(ros.phase)) for _, _, msg, ros in
                 make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/breve/mission/phase"])]
    pt = np.array([t for t, _ in phase])
    pv = np.array([p for _, p in phase])
    t = np.array(sorted(ref.s_min_j))
    s = np.array([ref.s_min_j[k] for k in t])
    operational = pv[np.searchsorted(pt, t, side="right") - 1] == 1
    patched = np.isin(t, [round(x * 1e9) for x in NAN_AT + INF_AT])
    assert patched.sum() == 15 and operational[patched].all()
    assert recs["s_min_J_min"]["value"] == s[operational & ~patched].min()
    assert recs["s_min_J_min"]["n"] == operational.sum()


def test_the_report_shows_every_bad_run_and_its_reason(night: Night) -> None:
    from analysis.report.latex import write_report
    from analysis.report.render import tex_escape

    res = write_report(night.checkin, pdf=False)
    tex = res.tex_path.read_text()
    section = tex[tex.index("Run status"):]
    for name, (_, status) in BAD.items():
        run = night.runs[name]
        row = next(ln for ln in section.splitlines() if ln.startswith(tex_escape(run["run"]) + " ")
                   or ln.startswith("\\texttt{" + tex_escape(run["run"])))
        assert f"& {status} &" in row, (name, row)
        assert tex_escape(run["reasons"][0]) in row, name


def _reason_cell(layout: str, run: str, reason: str) -> str:
    """The text of ``run``'s reasons cell in the PDF's Run status table (pdftotext -layout):
    from where the reason starts on the run's row, down to the next row."""
    lines = layout[layout.rindex("Run status"):].splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.split()[:1] == [run])
    col = lines[i].find(reason[:12])
    assert col > 0, (run, lines[i])
    cell = [lines[i][col:]]
    for ln in lines[i + 1:]:
        if not ln.strip() or not ln[:8].isspace():  # a blank line or the next run's row
            break
        cell.append(ln[col:])
    return "".join(c.strip().removesuffix("-") for c in cell)


@pytest.mark.tex
@pytest.mark.skipif(not HAVE_TEX, reason="latexmk/pdftotext not installed")
def test_the_pdf_report_prints_the_bad_runs(night: Night) -> None:
    """Compiled and read back: each bad run's row says its status and the start of its reasons."""
    import re
    import subprocess

    from analysis.report.latex import write_report

    res = write_report(night.checkin, pdf=True)
    assert res.pdf_path is not None, res.pdf_skipped_reason
    layout = subprocess.run(["pdftotext", "-layout", str(res.pdf_path), "-"], capture_output=True, text=True,
                            check=True).stdout
    def flat(x: str) -> str:
        return re.sub(r"[\s-]+", "", x)

    for name, (_, status) in BAD.items():
        run = night.runs[name]
        row = next(ln for ln in layout[layout.rindex("Run status"):].splitlines() if ln.split()[:1] == [run["run"]])
        assert f" {status} " in row, (name, row)
        cell = _reason_cell(layout, run["run"], run["reasons"][0])
        want = flat(run["reasons"][0])[:50]
        assert flat(cell).startswith(want), (name, cell[:120], want)
