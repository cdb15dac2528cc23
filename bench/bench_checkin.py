"""End-to-end check-in benchmark: cold cache, warm cache, and the mcap-ros2-support pipeline.

    .venv/bin/python bench/bench_checkin.py [--repeats 3] [--scale]

In one run, on the demo campaign (generated into bench/data/checkin/ once):
  cold      our ingest, empty ingest + result caches
  warm      the same caches again (nothing changed)
  mcap-ros2 the same check-in with the ingest switched to mcap-ros2-support decoding
and with --scale, the cold check-in at 2x and 4x the mission length and with 1/3, 2/3, 3/3 of the
variants (and 2 seeds). Prints medians and ratios; copy them into BENCHMARKS.md.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from analysis.checkin.orchestrator import DEMO_TEMPLATE, find_logs, run_checkin  # noqa: E402
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign  # noqa: E402

DATA = HERE / "data" / "checkin"


def logs_for(name: str, **kw) -> Path:
    out = DATA / name
    if not find_logs(out, "*.mcap"):
        t = time.perf_counter()
        simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **kw)
        print(f"  generated {name} in {time.perf_counter() - t:.1f} s", flush=True)
    return out


def timed(logs: Path, cache: Path | bool, decoder: str = "native") -> float:
    out = Path(tempfile.mkdtemp(prefix="bench-checkin-"))
    t = time.perf_counter()
    run_checkin(DEMO_TEMPLATE, logs=logs, out=out / "c", cache_dir=cache, progress=False, decoder=decoder)
    dt = time.perf_counter() - t
    shutil.rmtree(out, ignore_errors=True)
    return dt


def cold_warm_ref(logs: Path, repeats: int) -> dict[str, float]:
    cold, warm, ref = [], [], []
    for _ in range(repeats):
        cache = Path(tempfile.mkdtemp(prefix="bench-cache-"))
        cold.append(timed(logs, cache))
        warm.append(timed(logs, cache))
        shutil.rmtree(cache, ignore_errors=True)
        ref.append(timed(logs, False, decoder="mcap-ros2"))
    return {"cold": statistics.median(cold), "warm": statistics.median(warm), "mcap-ros2": statistics.median(ref)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scale", action="store_true")
    args = ap.parse_args()
    print(f"cores={os.cpu_count()}  repeats={args.repeats}", flush=True)
    base = logs_for("default")
    n = len(find_logs(base, "*.mcap"))
    r = cold_warm_ref(base, args.repeats)
    print(f"demo campaign ({n} runs): cold {r['cold']:.2f} s, warm {r['warm']:.2f} s, mcap-ros2 {r['mcap-ros2']:.2f} s")
    print(f"  mcap-ros2 / cold = {r['mcap-ros2'] / r['cold']:.1f}x   cold / warm = {r['cold'] / r['warm']:.1f}x", flush=True)
    if not args.scale:
        return
    from analysis.demo.campaign import load_campaign

    duration = load_campaign(DEFAULT_CAMPAIGN).duration
    for k in (2, 4):
        logs = logs_for(f"x{k}", duration=duration * k)
        cold = statistics.median(timed(logs, Path(tempfile.mkdtemp(prefix="bench-cache-"))) for _ in range(args.repeats))
        print(f"mission length x{k}: cold {cold:.2f} s ({cold / r['cold']:.2f}x of x1)", flush=True)
    names = sorted(p.stem for p in find_logs(base, "*.mcap"))
    for frac in (3, 6):
        sub = DATA / f"variants{frac}"
        sub.mkdir(parents=True, exist_ok=True)
        for p in find_logs(base, "*.mcap"):
            if p.stem in names[:frac] or p.stem == "incumbent":
                if not (sub / p.name).exists():
                    os.link(p, sub / p.name)
        cold = statistics.median(timed(sub, Path(tempfile.mkdtemp(prefix="bench-cache-"))) for _ in range(args.repeats))
        print(f"{len(find_logs(sub, '*.mcap'))} runs: cold {cold:.2f} s", flush=True)
    seeds = logs_for("seeds2", seeds=2)
    cold = statistics.median(timed(seeds, Path(tempfile.mkdtemp(prefix="bench-cache-"))) for _ in range(args.repeats))
    print(f"{len(find_logs(seeds, '*.mcap'))} runs (2 seeds): cold {cold:.2f} s", flush=True)


if __name__ == "__main__":
    main()
