"""Benchmark the MCAP ingest against mcap-ros2-support, rosbags and the decompression floor.

Run ``bench/make_ingest_logs.py`` first. Every figure is the median of ``--repeats`` runs in
this one process (the machine is noisy); the slow baselines run on the first ``--subset``
messages and are reported as msg/s. Peak memory is measured in a fresh subprocess
(tracemalloc peak and ru_maxrss growth) against the bytes of the decoded columns.

Usage: .venv/bin/python bench/bench_ingest.py [--repeats 5] [--subset 100000]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from benchutil import median_time  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
DATA = HERE / "data"
FLAT, MULTI = DATA / "flat_1m.mcap", DATA / "multi.mcap"




def floor(path: Path) -> float:
    """Read and zstd-decompress every chunk, nothing else (chunk list from mcap's own summary)."""
    import zstandard
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        idx = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    dec = zstandard.ZstdDecompressor()

    def run() -> None:
        with open(path, "rb") as fh:
            for c in idx:
                fh.seek(c.chunk_start_offset + c.chunk_length - c.compressed_size)
                dec.decompress(fh.read(c.compressed_size), max_output_size=c.uncompressed_size)
    return run


def ours(path: Path, topics: list[str] | None):
    from analysis.ingest import open_log

    def run() -> int:
        log = open_log(path, cache_dir=False)
        want = topics or [c.topic for c in log.channels if log.decoder(c.topic).fast]
        cols = log.read(want)
        return sum(len(c["log_time_ns"]) for c in cols.values())
    return run


def mcap_ros2_baseline(path: Path, topics: list[str], subset: int) -> float:
    """msg/s of mcap-ros2-support iter_decoded_messages building the same arrays."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t0 = time.perf_counter()
    cols: dict[str, dict[str, list]] = {}
    n = 0
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, m, msg in reader.iter_decoded_messages(topics=topics):
            c = cols.setdefault(ch.topic, {})
            c.setdefault("log_time_ns", []).append(m.log_time)
            for k in msg.__slots__ if hasattr(msg, "__slots__") else vars(msg):
                c.setdefault(k, []).append(getattr(msg, k))
            n += 1
            if n >= subset:
                break
    for c in cols.values():
        for k, v in c.items():
            c[k] = np.array(v) if k != "stamp" else v
    return n / (time.perf_counter() - t0)


def _raw(path: Path, topics: list[str], subset: int) -> list[tuple[str, str, bytes]]:
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as fh:
        for sc, ch, m in make_reader(fh).iter_messages(topics=topics):
            out.append((ch.topic, sc.name, m.data))
            if len(out) >= subset:
                break
    return out


def _typestore(path: Path):
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with open(path, "rb") as fh:
        s = make_reader(fh).get_summary()
    for sc in s.schemas.values():
        text = sc.data.decode().split("=" * 80)[0]
        store.register(get_types_from_msg(text, sc.name))
    return store


def rosbags_baseline(path: Path, topics: list[str], subset: int) -> float:
    """msg/s of rosbags deserialize_cdr building per-field arrays (payloads read beforehand)."""
    store = _typestore(path)
    raws = _raw(path, topics, subset)
    t0 = time.perf_counter()
    cols: dict[str, dict[str, list]] = {}
    for topic, typ, data in raws:
        msg = store.deserialize_cdr(data, typ)
        c = cols.setdefault(topic, {})
        for k in msg.__dataclass_fields__:
            c.setdefault(k, []).append(getattr(msg, k))
    for c in cols.values():
        for k, v in c.items():
            try:
                c[k] = np.array(v)
            except ValueError:
                c[k] = v
    return len(raws) / (time.perf_counter() - t0)


def general_pairs(path: Path, topics: list[str], subset: int, repeats: int) -> dict[str, float]:
    """Our general path vs rosbags ``deserialize_cdr`` on the same payloads, alternating runs.

    Ours: decode already decompressed chunks into finished columns. rosbags: deserialize each
    payload (read beforehand) into its message object, no columns built (in its favour).
    """
    from analysis.ingest import chunks as ck
    from analysis.ingest import open_log
    from analysis.ingest.fileio import open_file

    store = _typestore(path)
    raws = _raw(path, topics, subset)
    log = open_log(path, cache_dir=False)
    bufs = []
    ids = {log.channel(t).id: t for t in topics}
    with open_file(path) as fh:
        for ref in log._scan.chunks:
            buf = ck.read_chunk(fh, ref, log.limits)
            for cid, t in ids.items():
                if ref.index and cid in ref.index:
                    s, n, _ = ck.locate_messages(buf, ref.index[cid][0], cid)
                    bufs.append((t, buf, s, n))
    total = sum(len(s) for _, _, s, _ in bufs)

    def ours() -> None:
        decs = {t: log.decoder(t) for t in topics}
        sinks = {t: decs[t].sink(0, None) for t in topics}
        for t, buf, s, n in bufs:
            sinks[t].feed(buf, s, n)
        for t in topics:
            sinks[t].finish()

    def rosbags() -> None:
        for _, typ, data in raws:
            store.deserialize_cdr(data, typ)

    pairs = [(median_time(ours, 1), median_time(rosbags, 1)) for _ in range(repeats)]
    return {
        "messages": total,
        "ours_msg_s": total / statistics.median(p[0] for p in pairs),
        "rosbags_deserialize_msg_s": len(raws) / statistics.median(p[1] for p in pairs),
        "ratio": statistics.median((total / a) / (len(raws) / b) for a, b in pairs),
    }


MEM_SNIPPET = r"""
import json, sys, tracemalloc
sys.path.insert(0, sys.argv[2])
from analysis.ingest import open_log
def hwm():  # VmHWM, not ru_maxrss: ru_maxrss survives execve and would report the parent's peak
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
before = hwm()
tracemalloc.start()
log = open_log(sys.argv[1], cache_dir=False)
cols = log.read([c.topic for c in log.channels if log.decoder(c.topic).fast])
cur, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
after = hwm()
decoded = sum(a.nbytes for c in cols.values() for a in c.values())
print(json.dumps({"decoded": decoded, "tracemalloc_peak": peak, "rss_growth": (after - before) * 1024}))
"""


def memory(path: Path) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", MEM_SNIPPET, str(path), str(HERE.parent)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def cache_timings(path: Path, topics: list[str], repeats: int, cache_fixed: bool) -> dict[str, float]:
    """Seconds for a cache miss (fresh cache folder: sha256 + decode + Parquet write), a hit
    (the sha256 of the whole file, then the Parquet read), a hit whose caller passes the sha256
    it computed anyway (``open_log(..., sha256=)``, as a check-in does for its manifest), and
    no cache; and the sha256 alone."""
    import shutil
    import tempfile

    from analysis.ingest import open_log
    from analysis.provenance import sha256_file

    d = tempfile.mkdtemp(prefix="ingest-cache-", dir=DATA)
    try:
        t0 = time.perf_counter()
        open_log(path, cache_dir=d, cache_fixed=cache_fixed).read(topics)
        miss = time.perf_counter() - t0
        sha = sha256_file(path)

        def hit(given: str | None) -> None:
            log = open_log(path, cache_dir=d, cache_fixed=cache_fixed, sha256=given)
            log.read(topics)
            assert log.cache_stats["hits"] == len(topics)
        t_hit = median_time(lambda: hit(None), repeats)
        t_given = median_time(lambda: hit(sha), repeats)
        t_nocache = median_time(lambda: open_log(path, cache_dir=False).read(topics), repeats)
        t_sha = median_time(lambda: sha256_file(path), repeats)
    finally:
        shutil.rmtree(d, ignore_errors=True)
    return {"miss_s": miss, "hit_s": t_hit, "hit_sha256_given_s": t_given, "no_cache_s": t_nocache, "sha256_s": t_sha}


def raw_pairs(path: Path, repeats: int) -> dict[str, float]:
    """Raw records: ``Log.messages()`` (every message: channel, sequence, times, payload bytes,
    file order) against mcap's ``iter_messages(log_time_order=False)``, alternating runs."""
    from mcap.reader import make_reader

    from analysis.ingest import open_log

    def ours() -> int:
        return sum(len(m.data) for m in open_log(path, cache_dir=False).messages())

    def theirs() -> int:
        with open(path, "rb") as fh:
            return sum(len(m.data) for _, _, m in make_reader(fh).iter_messages(log_time_order=False))

    assert ours() == theirs()
    with open(path, "rb") as fh:
        n = sum(make_reader(fh).get_summary().statistics.channel_message_counts.values())
    pairs = [(median_time(ours, 1), median_time(theirs, 1)) for _ in range(repeats)]
    return {
        "messages": n,
        "ours_msg_s": n / statistics.median(p[0] for p in pairs),
        "mcap_iter_messages_msg_s": n / statistics.median(p[1] for p in pairs),
        "ratio": statistics.median(b / a for a, b in pairs),
    }


def check_timing(path: Path, repeats: int) -> dict[str, float]:
    """``Log.check()``: every chunk read and CRC-checked, and the data section's CRC when written."""
    from analysis.ingest import open_log

    return {"check_s": median_time(lambda: open_log(path, cache_dir=False).check(), repeats)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--subset", type=int, default=100_000)
    args = ap.parse_args()
    for p in (FLAT, MULTI):
        if not p.exists():
            sys.exit(f"{p} missing: run bench/make_ingest_logs.py first")
    from analysis.ingest import open_log

    res: dict[str, object] = {"cores": os.cpu_count(), "repeats": args.repeats, "subset": args.subset}
    for name, path in (("flat", FLAT), ("multi", MULTI)):
        log = open_log(path, cache_dir=False)
        fixed = [c.topic for c in log.channels if log.decoder(c.topic).fast]
        n_fixed = sum(c.count for c in log.channels if c.topic in fixed)
        # ours and the floor alternate, so each pair sees the same load on this shared machine
        run_ours, run_floor = ours(path, fixed), floor(path)
        pairs = [(median_time(run_ours, 1), median_time(run_floor, 1)) for _ in range(args.repeats)]
        t_ours = statistics.median(p[0] for p in pairs)
        t_floor = statistics.median(p[1] for p in pairs)
        r = {
            "fixed_topics": len(fixed), "fixed_messages": n_fixed,
            "ours_s": t_ours, "ours_msg_s": n_fixed / t_ours,
            "floor_s": t_floor, "ours_over_floor": statistics.median(a / b for a, b in pairs),
        }
        r["mcap_ros2_msg_s"] = mcap_ros2_baseline(path, fixed, args.subset)
        r["rosbags_msg_s"] = rosbags_baseline(path, fixed, args.subset)
        r["x_mcap_ros2"] = r["ours_msg_s"] / r["mcap_ros2_msg_s"]
        r["x_rosbags"] = r["ours_msg_s"] / r["rosbags_msg_s"]
        r["memory"] = memory(path)
        r["memory"]["peak_over_decoded"] = r["memory"]["tracemalloc_peak"] / r["memory"]["decoded"]
        r["memory"]["rss_over_decoded"] = r["memory"]["rss_growth"] / r["memory"]["decoded"]
        res[name] = r
    general = ["/bench/varlen", "/breve/mission/phase"]
    res["general"] = {"topics": general, **general_pairs(MULTI, general, args.subset, args.repeats)}
    res["raw_messages_multi"] = raw_pairs(MULTI, max(3, args.repeats // 2))
    res["check"] = {"flat": check_timing(FLAT, 3), "multi": check_timing(MULTI, 3)}
    res["cache"] = {
        "flat_fixed (cache_fixed=True)": cache_timings(FLAT, ["/bench/flat"], args.repeats, True),
        "multi_general": cache_timings(MULTI, general, args.repeats, False),
    }
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
