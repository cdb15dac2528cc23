"""Write the ingest benchmark logs into bench/data/ (git-ignored).

1. ``flat_1m.mcap``: 1,000,000 messages at 1 kHz of a flat controller state (a stamp and
   20 float64 values), zstd chunks of 1 MiB.
2. ``multi.mcap``: the demo topics interleaved: /breve/state, /breve/com, /breve/witness at
   1 kHz, /breve/base, /breve/ee at 100 Hz, /breve/mission/phase (with a string) at 10 Hz,
   plus /bench/varlen (strings and sequences) at 100 Hz; 200 s.

Payloads are laid out by hand with ``struct`` from the .msg definitions (CDR little endian),
independently of the decoder under test.

Usage: .venv/bin/python bench/make_ingest_logs.py [--n 1000000] [--seconds 200]
"""
from __future__ import annotations

import argparse
import struct
import time
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
MSG = HERE.parent / "analysis" / "demo" / "msgs" / "breve_msgs" / "msg"
SEP = "=" * 80
TIME = f"{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
FLAT_FIELDS = [f"q{i}" for i in range(7)] + [f"qd{i}" for i in range(7)] + ["s_min_j", "s_min_g", "cond_j", "cond_g", "lambda_j", "lambda_g"]
FLAT_DEF = "builtin_interfaces/Time stamp\n" + "".join(f"float64 {n}\n" for n in FLAT_FIELDS) + TIME
VARLEN_DEF = "builtin_interfaces/Time stamp\nstring label\nfloat64[] samples\nint32[] ids\nstring[] tags\nfloat64 value\n" + TIME
HDR = b"\x00\x01\x00\x00"


def _stamp(t_ns: int) -> tuple[int, int]:
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


def flat_payloads(n: int, seed: int = 0) -> tuple[np.ndarray, list[bytes]]:
    """(values (n, 20), payloads) of the flat message."""
    vals = np.random.default_rng(seed).normal(size=(n, 20))
    rec = np.zeros(n, dtype=[("h", "V4"), ("sec", "<i4"), ("nsec", "<u4"), ("x", "<f8", (20,))])
    t = np.arange(n, dtype=np.int64) * 1_000_000
    rec["h"] = np.void(HDR)
    rec["sec"], rec["nsec"], rec["x"] = t // 1_000_000_000, t % 1_000_000_000, vals
    raw = rec.tobytes()
    size = rec.dtype.itemsize
    return vals, [raw[i * size:(i + 1) * size] for i in range(n)]


def write_flat(path: Path, n: int) -> None:
    _, payloads = flat_payloads(n)
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="bench")
        sid = w.register_schema("bench_msgs/msg/FlatState", "ros2msg", FLAT_DEF.encode())
        ch = w.register_channel("/bench/flat", "cdr", sid)
        add = w.add_message
        for i, d in enumerate(payloads):
            t = i * 1_000_000
            add(ch, log_time=t, data=d, publish_time=t, sequence=i)
        w.finish()


def _demo(name: str) -> str:
    return (MSG / f"{name}.msg").read_text() + "\n" + TIME


def _fixed(fmt: str, rng: np.random.Generator, nfloat: int):
    s = struct.Struct("<" + fmt)
    def make(t_ns: int) -> bytes:
        sec, nsec = _stamp(t_ns)
        return HDR + s.pack(sec, nsec, *rng.normal(size=nfloat).tolist())
    return make


def varlen_payload(t_ns: int, rng: np.random.Generator) -> bytes:
    """CDR of VARLEN_DEF laid out by hand (alignment relative to the byte after the header)."""
    sec, nsec = _stamp(t_ns)
    out = bytearray(struct.pack("<iI", sec, nsec))
    def align(k: int) -> None:
        out.extend(b"\x00" * (-len(out) % k))
    def string(s: str) -> None:
        b = s.encode() + b"\x00"
        align(4)
        out.extend(struct.pack("<I", len(b)) + b)
    string(f"label-{t_ns % 97}")
    k = int(rng.integers(0, 16))
    align(4)
    out.extend(struct.pack("<I", k))
    if k:
        align(8)
        out.extend(struct.pack(f"<{k}d", *rng.normal(size=k)))
    m = int(rng.integers(0, 8))
    align(4)
    out.extend(struct.pack("<I", m))
    if m:
        out.extend(struct.pack(f"<{m}i", *rng.integers(-1000, 1000, m).tolist()))
    tags = [f"t{j}" for j in range(int(rng.integers(0, 4)))]
    align(4)
    out.extend(struct.pack("<I", len(tags)))
    for tg in tags:
        string(tg)
    align(8)
    out.extend(struct.pack("<d", float(rng.normal())))
    return HDR + bytes(out)


def write_multi(path: Path, seconds: float) -> None:
    rng = np.random.default_rng(1)
    # formats after the 8-byte stamp: all float64 fields start 8-aligned at offset 8
    topics = {
        "/breve/state": ("RobotState", 1, _fixed("iI40d", rng, 40)),
        "/breve/com": ("ComState", 1, _fixed("iI12d", rng, 12)),
        "/breve/witness": ("Witness", 1, None),
        "/breve/base": ("BaseState", 10, _fixed("iI15d", rng, 15)),
        "/breve/ee": ("EeState", 10, None),
        "/breve/mission/phase": ("MissionPhase", 100, None),
        "/bench/varlen": ("Varlen", 10, None),
    }
    wit = struct.Struct("<iI6dB")
    ee = struct.Struct("<iI14dB7xd")
    def witness(t: int) -> bytes:
        return HDR + wit.pack(*_stamp(t), *rng.random(6).tolist(), int(rng.integers(3)))
    def ee_state(t: int) -> bytes:
        return HDR + ee.pack(*_stamp(t), *rng.normal(size=14).tolist(), int(rng.integers(2)), float(rng.random()))
    def phase(t: int) -> bytes:
        sec, nsec = _stamp(t)
        p = int(t // 1_000_000_000 // 60) % 3
        name = ["approach", "operational", "retreat"][p].encode() + b"\x00"
        return HDR + struct.pack("<iIB3xI", sec, nsec, p, len(name)) + name
    makers = {"/breve/witness": witness, "/breve/ee": ee_state, "/breve/mission/phase": phase,
              "/bench/varlen": lambda t: varlen_payload(t, rng)}
    n_ms = int(seconds * 1000)
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="bench")
        chans = {}
        for topic, (name, _, _) in topics.items():
            text = VARLEN_DEF if name == "Varlen" else _demo(name)
            sid = w.register_schema(f"breve_msgs/msg/{name}", "ros2msg", text.encode())
            chans[topic] = w.register_channel(topic, "cdr", sid)
        for ms in range(n_ms):
            t = ms * 1_000_000
            for topic, (_, every, mk) in topics.items():
                if ms % every == 0:
                    data = (mk or makers[topic])(t)
                    w.add_message(chans[topic], log_time=t, data=data, publish_time=t, sequence=ms)
        w.add_metadata("breve_run", {"run_id": "bench", "targeting": "on"})
        w.finish()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--seconds", type=float, default=200.0)
    args = ap.parse_args()
    DATA.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    write_flat(DATA / "flat_1m.mcap", args.n)
    t1 = time.perf_counter()
    write_multi(DATA / "multi.mcap", args.seconds)
    t2 = time.perf_counter()
    for p in ("flat_1m.mcap", "multi.mcap"):
        print(f"{DATA / p}: {(DATA / p).stat().st_size / 1e6:.1f} MB")
    print(f"written in {t1 - t0:.1f} s and {t2 - t1:.1f} s")


if __name__ == "__main__":
    main()
