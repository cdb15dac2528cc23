"""End-to-end check-in benchmark (issue 4): cold cache, warm cache, and the mcap-ros2-support pipeline.

    .venv/bin/python bench/bench_checkin.py [--repeats 3] [--scale] [--jobs 2] [--quick]

In one run, on the demo campaign (9 variants, 60 s at 50 Hz; generated into bench/data/checkin/
once, reused afterwards):

  cold       ``run_checkin`` with our ingest and an empty cache folder (no Parquet column cache,
             no per-run results, no figures)
  warm       the same check-in again on that cache folder (nothing changed)
  mcap-ros2  the same check-in with the ingest switched to mcap-ros2-support decoding
             (``decoder="mcap-ros2"``, no cache: the reference pipeline, the baseline of the ratios)
  cold, cache off  our check-in with no cache folder at all (no Parquet / result / figure
             writes): the like-for-like comparison with mcap-ros2
  ... its fan-out  the part of that check-in spent in the Orchestrator's fan-out (the per-run
             work over the pool); the rest is drawing the overlays, tables, hashing
  per-run    the per-run stage alone (``process_run`` in this process, no cache), ours and
             mcap-ros2, summed over the runs: the part of the check-in the decoder changes

Every check-in uses ``jobs`` local processes (default 2 = the cores) and is timed in this process
after one untimed warm-up (imports paid once, as in a long-lived nightly job); ``cli`` rows time
``checkin run`` as a fresh process (interpreter start and imports included). With ``--scale``:
the cold / warm / mcap-ros2 trio again at 2x and 4x the mission length, and the cold check-in on
3, 6 and 9 of the variants. ``--quick``: 3 variants, 20 s at 10 Hz, one repeat, no --scale
(seconds; checks the script works). ``--campaign``: only the campaign scale of issue 15, 9
variants x 20 seeds x 240 s at 50 Hz (180 runs, 1.3 GB of logs; the mcap-ros2 baseline alone
takes about half an hour here, so ``--repeats 1``). Prints a Markdown table for BENCHMARKS.md.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from bench_scale import FanOutClock  # noqa: E402  (bench/ is on sys.path: the script's folder)

from analysis.checkin.orchestrator import run_checkin  # noqa: E402
from analysis.checkin.orchestrator.logs import find_logs  # noqa: E402
from analysis.checkin.runwork import process_run  # noqa: E402
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign  # noqa: E402
from analysis.demo.config import load_campaign  # noqa: E402
from analysis.resources import DEMO_TEMPLATE  # noqa: E402

DATA = HERE / "data" / "checkin"
CHECKIN = HERE.parent / ".venv" / "bin" / "checkin"


def logs_for(name: str, **kw) -> Path:
    """The logs of a campaign variant under bench/data/checkin/<name>, simulated if missing."""
    out = DATA / name
    if not find_logs(out, "*.mcap").logs:
        t = time.perf_counter()
        simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **kw)
        print(f"  generated {name} in {time.perf_counter() - t:.1f} s", flush=True)
    return out


def subset(base: Path, name: str, k: int) -> Path:
    """A folder of hard links to the first ``k`` variants of ``base`` (campaign order)."""
    order = list(load_campaign(DEFAULT_CAMPAIGN).variants)[:k]
    sub = DATA / name
    sub.mkdir(parents=True, exist_ok=True)
    for v in order:
        if not (sub / f"{v}.mcap").exists():
            os.link(base / f"{v}.mcap", sub / f"{v}.mcap")
    return sub


def read_through(folder: Path) -> None:
    """Read every log of ``folder`` once (into the page cache): 1.3 GB at campaign scale, which a
    first timed check-in would otherwise read from disk and the later modes from memory."""
    for p in find_logs(folder, "*.mcap").logs:
        with p.open("rb") as fh:
            while fh.read(1 << 24):
                pass


def subset_runs(base: Path, name: str, seed: int = 0) -> Path:
    """A folder of hard links to one seed's log of every variant of ``base`` (``*_s<seed>.mcap``)."""
    sub = DATA / name
    sub.mkdir(parents=True, exist_ok=True)
    for p in find_logs(base, f"*_s{seed}.mcap").logs:
        if not (sub / p.name).exists():
            os.link(p, sub / p.name)
    return sub


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed_checkin(logs: Path, cache: Path | bool, jobs: int, decoder: str = "native") -> float:
    """Seconds for one ``run_checkin`` into a scratch folder (its CPU seconds, this process and
    its reaped workers, are appended to :data:`CPU` under the same call)."""
    out = Path(tempfile.mkdtemp(prefix="bench-checkin-"))
    try:
        with FanOutClock() as clock:
            t, c = time.perf_counter(), _cpu()
            run_checkin(DEMO_TEMPLATE, logs=logs, out=out / "c", cache_dir=cache, jobs=jobs, progress=False,
                        decoder=decoder)
            CPU.append(_cpu() - c)
            dt = time.perf_counter() - t
        FAN.append(clock.seconds)
        return dt
    finally:
        shutil.rmtree(out, ignore_errors=True)


#: CPU seconds of the last timed_checkin calls (load-independent: what the check-in cost the machine)
CPU: list[float] = []
#: seconds of the Orchestrator's fan-out (the per-run work over the pool) in the same calls
FAN: list[float] = []


def timed_cli(logs: Path, cache: Path, jobs: int) -> float:
    """Seconds for ``checkin run`` as a new process (interpreter, imports, the check-in)."""
    out = Path(tempfile.mkdtemp(prefix="bench-checkin-cli-"))
    try:
        t = time.perf_counter()
        subprocess.run([str(CHECKIN), "run", "--logs", str(logs), "--out", str(out / "c"), "--cache", str(cache),
                        "--jobs", str(jobs)], check=True, capture_output=True)
        return time.perf_counter() - t
    finally:
        shutil.rmtree(out, ignore_errors=True)


def per_run(logs: Path, decoder: str) -> float:
    """Seconds of ``process_run`` over every log, sequentially in this process, no cache."""
    t = time.perf_counter()
    for p in find_logs(logs, "*.mcap").logs:
        res = process_run(str(p), template_path=str(DEMO_TEMPLATE), decoder=decoder)
        assert res.run.status != "failed", res.run.reasons
    return time.perf_counter() - t


def trio(logs: Path, repeats: int, jobs: int, *, cli: bool = False, stage: bool = True) -> dict[str, float]:
    """Medians of cold / warm / mcap-ros2 (and the per-run stage, the CLI) interleaved per repeat."""
    rows: dict[str, list[float]] = {}

    def add(name: str, fn: Callable[[], float]) -> None:
        n = len(CPU)
        rows.setdefault(name, []).append(fn())
        if len(CPU) > n:
            rows.setdefault(f"{name} (CPU s)", []).append(CPU[-1])
            if name in ("cold", "mcap-ros2", "cold, cache off"):
                rows.setdefault(f"{name}: its fan-out", []).append(FAN[-1])

    for _ in range(repeats):
        cache = Path(tempfile.mkdtemp(prefix="bench-cache-"))
        try:
            add("cold", lambda: timed_checkin(logs, cache, jobs))
            add("warm", lambda: timed_checkin(logs, cache, jobs))
        finally:
            shutil.rmtree(cache, ignore_errors=True)
        add("mcap-ros2", lambda: timed_checkin(logs, False, jobs, decoder="mcap-ros2"))
        add("cold, cache off", lambda: timed_checkin(logs, False, jobs))
        if stage:
            add("per-run, ours", lambda: per_run(logs, "native"))
            add("per-run, mcap-ros2", lambda: per_run(logs, "mcap-ros2"))
        if cli:
            cache = Path(tempfile.mkdtemp(prefix="bench-cache-cli-"))
            try:
                add("cli cold", lambda: timed_cli(logs, cache, jobs))
                add("cli warm", lambda: timed_cli(logs, cache, jobs))
            finally:
                shutil.rmtree(cache, ignore_errors=True)
    return {k: statistics.median(v) for k, v in rows.items()}


def print_trio(label: str, n: int, r: dict[str, float]) -> None:
    print(f"\n{label} ({n} runs)")
    print("| what | median (s) | ratio |\n|---|---:|---|")
    r = dict(sorted(r.items(), key=lambda kv: (kv[0].endswith("(CPU s)"), kv[0].endswith("fan-out"))))
    notes = {
        "cold": f"mcap-ros2 / cold = {r['mcap-ros2'] / r['cold']:.1f}x",
        "warm": f"cold / warm = {r['cold'] / r['warm']:.1f}x",
        "mcap-ros2": "baseline",
    }
    if "per-run, ours" in r:
        notes["per-run, ours"] = f"mcap-ros2 / ours = {r['per-run, mcap-ros2'] / r['per-run, ours']:.1f}x"
        notes["per-run, mcap-ros2"] = "baseline of the row above"
    notes["cold, cache off"] = f"mcap-ros2 / this = {r['mcap-ros2'] / r['cold, cache off']:.1f}x"
    if "cold: its fan-out" in r:
        notes["cold: its fan-out"] = f"mcap-ros2's fan-out / this = {r['mcap-ros2: its fan-out'] / r['cold: its fan-out']:.1f}x"
        notes["cold, cache off: its fan-out"] = (f"mcap-ros2's fan-out / this = "
                                                 f"{r['mcap-ros2: its fan-out'] / r['cold, cache off: its fan-out']:.1f}x")
    if "cold (CPU s)" in r:
        notes["cold (CPU s)"] = f"mcap-ros2 / cold = {r['mcap-ros2 (CPU s)'] / r['cold (CPU s)']:.1f}x"
        notes["warm (CPU s)"] = f"cold / warm = {r['cold (CPU s)'] / r['warm (CPU s)']:.1f}x"
    if "cli cold" in r:
        notes["cli warm"] = f"cli cold / cli warm = {r['cli cold'] / r['cli warm']:.1f}x"
    for k, v in r.items():
        print(f"| {k} | {v:.2f} | {notes.get(k, '')} |")
    sys.stdout.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--scale", action="store_true", help="also 2x/4x mission length and 3/6/9 variants")
    ap.add_argument("--quick", action="store_true", help="a tiny campaign, one repeat (checks the script)")
    ap.add_argument("--campaign", action="store_true",
                    help="only the campaign scale: 9 variants x 20 seeds x 240 s at 50 Hz (180 runs, 1.3 GB)")
    args = ap.parse_args()
    load = os.getloadavg()
    print(f"cores={os.cpu_count()} jobs={args.jobs} repeats={args.repeats} "
          f"load average at start {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", flush=True)
    if args.quick:
        logs = logs_for("quick", duration=20.0, rate=10.0, variants=["incumbent", "low_onset", "incumbent_off"])
        timed_checkin(logs, False, args.jobs)  # warm-up
        print_trio("quick campaign, 20 s at 10 Hz", len(find_logs(logs, "*.mcap").logs), trio(logs, 1, args.jobs))
        return
    if args.campaign:
        logs = logs_for("campaign_9x20x240", duration=240.0, seeds=20)
        timed_checkin(subset_runs(logs, "campaign_warmup"), False, args.jobs)  # warm-up: one seed of each variant
        read_through(logs)  # every log in the page cache, so the first timed mode reads no more from disk than the others
        print_trio("campaign scale, 9 variants x 20 seeds x 240 s at 50 Hz", len(find_logs(logs, "*.mcap").logs),
                   trio(logs, args.repeats, args.jobs, stage=False))
        print(f"\nload average at end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        return
    base = logs_for("default")
    timed_checkin(base, False, args.jobs)  # warm-up: imports, a forked pool once
    r1 = trio(base, args.repeats, args.jobs, cli=True)
    print_trio("demo campaign, 60 s at 50 Hz", len(find_logs(base, "*.mcap").logs), r1)
    if args.scale:
        duration = load_campaign(DEFAULT_CAMPAIGN).duration
        grow: dict[str, dict[str, float]] = {"x1": r1}
        for k in (2, 4):
            logs = logs_for(f"x{k}", duration=duration * k)
            grow[f"x{k}"] = trio(logs, args.repeats, args.jobs)
            print_trio(f"mission length x{k} ({duration * k:.0f} s)", len(find_logs(logs, "*.mcap").logs), grow[f"x{k}"])
        print("\n| mission | cold (s) | warm (s) | mcap-ros2 (s) | per-run ours (s) | per-run mcap-ros2 (s) "
              "| cold / cold x1 | mcap-ros2 / cold |\n|---|---:|---:|---:|---:|---:|---:|---:|")
        for k, r in grow.items():
            print(f"| {k} | {r['cold']:.2f} | {r['warm']:.2f} | {r['mcap-ros2']:.2f} | {r['per-run, ours']:.2f} "
                  f"| {r['per-run, mcap-ros2']:.2f} | {r['cold'] / r1['cold']:.2f} | {r['mcap-ros2'] / r['cold']:.1f} |")
        colds: dict[int, list[float]] = {3: [], 6: [], 9: []}
        for _ in range(args.repeats):  # interleaved, so the machine's load hits each size alike
            for k in colds:
                colds[k].append(_cold(subset(base, f"variants{k}", k), args.jobs))
        med = {k: statistics.median(v) for k, v in colds.items()}
        print("\n| variants | cold (s) | cold / cold of 9 |\n|---:|---:|---:|")
        for k, cold in med.items():
            print(f"| {k} | {cold:.2f} | {cold / med[9]:.2f} |", flush=True)
    print(f"\nload average at end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


def _cold(logs: Path, jobs: int) -> float:
    cache = Path(tempfile.mkdtemp(prefix="bench-cache-"))
    try:
        return timed_checkin(logs, cache, jobs)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
