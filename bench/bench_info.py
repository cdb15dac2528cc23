"""``checkin info`` and ``checkin init`` as whole commands, against the mcap reference reader.

1. ``checkin info --json --no-cache FILE`` (every channel decoded, every chunk CRC-checked)
   against ``bench/ref_read.py FILE`` (mcap's reader decoding every message with
   mcap-ros2-support / json), whole processes in turn (A B A B ...), the ratio taken pair by
   pair; FILE: the recording of the most channels in the shared real recordings, and a log of
   59,000 one-message channels of one schema (issue 25's timing; RELIABILITY.md's 3.24 s).
2. ``checkin init`` on logs of N one-message channels (N = 3,000 .. 48,000): its time must grow
   no faster than N (issue 25: 65,535 channels took 69 s).

Every figure is a median (this machine is noisy). Usage:
    .venv/bin/python bench/bench_info.py [--rounds 7] [--real DIR]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))


def _run(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)
    return time.perf_counter() - t0


def paired(a: list[str], b: list[str], rounds: int) -> tuple[float, float, float]:
    """Medians of A's and B's wall seconds and of the per-pair ratio A / B (one warm-up each)."""
    _run(a)
    _run(b)
    ta, tb, ratio = [], [], []
    for _ in range(rounds):
        x, y = _run(a), _run(b)
        ta.append(x)
        tb.append(y)
        ratio.append(x / y)
    return statistics.median(ta), statistics.median(tb), statistics.median(ratio)


def most_channels(folder: Path) -> Path:
    from analysis.ingest import open_log

    return max(sorted(folder.glob("*/*.mcap")), key=lambda p: len(open_log(p, cache_dir=False).channels))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--real", type=Path, default=Path(os.environ.get(
        "BREVE_SHARED_TESTDATA", REPO.parent / "shared" / "testdata")) / "real-recordings")
    ap.add_argument("--sizes", type=int, nargs="+", default=[3000, 12000, 48000])
    args = ap.parse_args()
    from tests.ingest.conftest import write_many_channels

    py = sys.executable
    info = [py, "-m", "analysis.cli", "info", "--json", "--no-cache"]
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        if args.real.is_dir():
            files.append(most_channels(args.real))
        else:
            print(f"(no real recordings at {args.real}: place them with python scripts/real_recordings.py place --mirror DIR)")
        files.append(write_many_channels(Path(tmp) / "many59k.mcap", 59000))
        print("| file | channels | info, s | mcap reference, s | info / reference |")
        print("|---|---:|---:|---:|---:|")
        from analysis.ingest import open_log

        for f in files:
            n = len(open_log(f, cache_dir=False).channels)
            a, b, r = paired([*info, str(f)], [py, str(HERE / "ref_read.py"), str(f)], args.rounds)
            print(f"| {f.name} | {n:,} | {a:.2f} | {b:.2f} | {r:.2f} |")
        print()
        print("| channels | init, s | s per 1,000 channels |")
        print("|---:|---:|---:|")
        for n in args.sizes:
            log = write_many_channels(Path(tmp) / f"many{n}.mcap", n)
            out = Path(tmp) / f"s{n}.yaml"
            times = []
            for _ in range(max(3, args.rounds // 2)):
                out.unlink(missing_ok=True)
                times.append(_run([py, "-m", "analysis.cli", "init", str(log), "--out", str(out)]))
            med = statistics.median(times)
            print(f"| {n:,} | {med:.2f} | {med / n * 1000:.3f} |")


if __name__ == "__main__":
    main()
