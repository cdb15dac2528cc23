"""Scale of the check-in (issue 6): Monte-Carlo campaigns on dask, seeds, mission length, memory.

    .venv/bin/python bench/bench_scale.py [--repeats 3] [--seeds 20] [--parts dask,seeds,memory] [--quick]

Logs are simulated once into bench/data/scale/ (git-ignored) and reused. Every check-in here runs
with the cache off (``cache_dir=False``: every log decoded, every run reduced, every figure drawn).

dask     The Monte-Carlo campaign (9 variants x ``--seeds`` seeds, 60 s at 50 Hz) checked in
         in this process (``jobs=1``, the baseline), over a local process pool (``jobs=2``), and
         on a dask ``LocalCluster`` with 1 and 2 worker processes (one thread each; the cluster
         is started before the clock, as an existing cluster would be; its start-up is printed
         apart). Reported: end-to-end time, the fan-out alone (per-run work + transport, timed
         around the Orchestrator's fan-out), the dask speed-up 1 -> 2 workers, and the per-run
         overhead of dask = (fan-out on 1 dask worker - fan-out in process) / runs.
seeds    The same campaign with 1, 5, 10 and 20 seeds per variant (hard links to its logs),
         over the local pool: how the check-in grows with the number of runs.
memory   Peak resident memory, each check-in in a fresh Python process (``jobs=2``): the peak
         of every worker *during each run* (``/proc/self/clear_refs`` resets the high-water
         mark before the run, ``VmHWM`` read after it) and the parent's peak (``VmHWM`` at the
         end), (a) as the campaign grows 1x -> 8x in runs at a fixed mission length (the 4x
         demo mission, 240 s; 2x-8x are hard links of the 1x logs, each decoded in full) and
         (b) as one run's mission grows 1x -> 16x: the bound is per run, not per campaign.

``--quick``: 3 variants x 2 seeds, 20 s at 10 Hz, one repeat: checks that the script works.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from analysis.checkin import orchestrator, runwork  # noqa: E402
from analysis.checkin.orchestrator import run_checkin  # noqa: E402
from analysis.checkin.orchestrator.logs import find_logs  # noqa: E402
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign  # noqa: E402
from analysis.demo.config import load_campaign  # noqa: E402
from analysis.resources import DEMO_TEMPLATE  # noqa: E402

DATA = HERE / "data" / "scale"
QUICK_VARIANTS = ["incumbent", "low_onset", "incumbent_off"]


# --- logs -----------------------------------------------------------------------------

def campaign_logs(name: str, **kw: Any) -> Path:
    """bench/data/scale/<name>, simulated (``simulate_campaign(**kw)``) when it holds no log."""
    out = DATA / name
    if not find_logs(out, "*.mcap").logs:
        t = time.perf_counter()
        simulate_campaign(DEFAULT_CAMPAIGN, out, progress=False, **kw)
        print(f"  simulated {name}: {len(find_logs(out, '*.mcap').logs)} runs in {time.perf_counter() - t:.0f} s", flush=True)
    return out


def linked(name: str, files: list[Path]) -> Path:
    """A folder of hard links (``<i>_<stem>.mcap`` keeps names unique) to ``files``."""
    out = DATA / name
    if len(find_logs(out, "*.mcap").logs) != len(files):
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        for i, f in enumerate(files):
            os.link(f, out / f"{i:03d}_{f.name}")
    return out


def seeds_subset(mc: Path, seeds: int, name: str) -> Path:
    files = [p for p in find_logs(mc, "*.mcap").logs if int(re.search(r"_s(\d+)$", p.stem).group(1)) < seeds]
    return linked(name, files)


# --- timing -----------------------------------------------------------------------------

class FanOutClock:
    """Wraps the Orchestrator's fan-out to time it (first run submitted -> last result in)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._orig = orchestrator._compute

    def __enter__(self) -> FanOutClock:
        def timed(*a: Any, **kw: Any):
            t = time.perf_counter()
            yield from self._orig(*a, **kw)
            self.seconds = time.perf_counter() - t

        orchestrator._compute = timed
        return self

    def __exit__(self, *exc: Any) -> None:
        orchestrator._compute = self._orig


def checkin_once(logs: Path, **kw: Any) -> tuple[float, float, int]:
    """(end-to-end s, fan-out s, runs) of one cache-off check-in into a scratch folder."""
    out = Path(tempfile.mkdtemp(prefix="bench-scale-"))
    try:
        with FanOutClock() as clock:
            t = time.perf_counter()
            res = run_checkin(DEMO_TEMPLATE, logs=logs, out=out / "c", cache_dir=False, progress=False, **kw)
            total = time.perf_counter() - t
        bad = [r.reasons for r in res.runs if r.status == "failed"]
        assert not bad, bad
        return total, clock.seconds, len(res.runs)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def part_dask(mc: Path, repeats: int) -> None:
    import warnings

    from dask.distributed import LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)  # no INFO lines when the clusters close
    warnings.filterwarnings("ignore", message="Port 8787 is already in use")
    n = len(find_logs(mc, "*.mcap").logs)
    print(f"\n## dask: Monte-Carlo campaign {mc.name}, {n} runs, cache off, medians of {repeats}", flush=True)
    clusters = {}
    for w in (1, 2):
        t = time.perf_counter()
        clusters[w] = LocalCluster(n_workers=w, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
        print(f"  LocalCluster({w} workers) start-up: {time.perf_counter() - t:.1f} s (not in the times below)")
    configs = {
        "in process (jobs=1)": {"jobs": 1},
        "process pool (jobs=2)": {"jobs": 2},
        "dask, 1 worker": {"scheduler": clusters[1].scheduler_address},
        "dask, 2 workers": {"scheduler": clusters[2].scheduler_address},
    }
    try:
        checkin_once(mc, **configs["dask, 2 workers"])  # warm-up: workers import the package once
        checkin_once(mc, **configs["dask, 1 worker"])
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in configs}
        for _ in range(repeats):
            for name, kw in configs.items():  # interleaved: the machine's load hits every config alike
                total, fan, _ = checkin_once(mc, **kw)
                times[name].append((total, fan))
    finally:
        for c in clusters.values():
            c.close()
    med = {k: (statistics.median(t for t, _ in v), statistics.median(f for _, f in v)) for k, v in times.items()}
    base_total, base_fan = med["in process (jobs=1)"]
    print("\n| configuration | end to end (s) | fan-out (s) | fan-out per run (ms) | end to end: in process / this |")
    print("|---|---:|---:|---:|---:|")
    for k, (total, fan) in med.items():
        print(f"| {k} | {total:.2f} | {fan:.2f} | {1000 * fan / n:.1f} | {base_total / total:.2f} |")
    d1, d2 = med["dask, 1 worker"], med["dask, 2 workers"]
    print(f"\ndask speed-up 1 -> 2 workers: end to end {d1[0] / d2[0]:.2f}x, fan-out {d1[1] / d2[1]:.2f}x")
    print(f"dask per-run overhead (fan-out, 1 worker vs in process): {1000 * (d1[1] - base_fan) / n:.1f} ms/run "
          f"(in-process work {1000 * base_fan / n:.1f} ms/run)")
    print(f"drawing + tables + hashing (end to end - fan-out, in process): {base_total - base_fan:.2f} s", flush=True)


def part_seeds(mc: Path, seeds: list[int], repeats: int) -> None:
    print(f"\n## seeds: {mc.name} cut to 1..{max(seeds)} seeds per variant, process pool jobs=2, cache off, "
          f"medians of {repeats}", flush=True)
    print("| seeds | runs | end to end (s) | fan-out (s) | end to end per run (ms) | x of 1 seed |\n|---:|---:|---:|---:|---:|---:|")
    first = None
    for k in seeds:
        logs = seeds_subset(mc, k, f"{mc.name}_seeds{k}")
        rows = [checkin_once(logs, jobs=2) for _ in range(repeats)]
        total = statistics.median(r[0] for r in rows)
        fan = statistics.median(r[1] for r in rows)
        n = rows[0][2]
        first = first or total
        print(f"| {k} | {n} | {total:.2f} | {fan:.2f} | {1000 * total / n:.0f} | {total / first:.2f} |", flush=True)


# --- memory -----------------------------------------------------------------------------

def _status_kb(field: str) -> int:
    text = Path("/proc/self/status").read_text()
    return int(re.search(rf"^{field}:\s+(\d+) kB", text, re.M).group(1))


def probed_process_run(*a: Any, **kw: Any) -> Any:
    """``process_run``, appending this process's peak resident memory during the run to the
    file ``BENCH_PROBE_FILE`` names (one JSON line per run; O_APPEND keeps workers' lines whole)."""
    Path("/proc/self/clear_refs").write_text("5")  # high-water mark := current RSS
    before = _status_kb("VmRSS")
    res = _PROCESS_RUN(*a, **kw)
    line = json.dumps({"pid": os.getpid(), "rss_before_kb": before, "peak_kb": _status_kb("VmHWM")}) + "\n"
    with open(os.environ["BENCH_PROBE_FILE"], "a") as fh:
        fh.write(line)
    return res


_PROCESS_RUN = runwork.process_run


def memory_probe(logs: str, jobs: int) -> None:
    """Child-process entry: one cache-off check-in, peaks printed as one JSON line."""
    import matplotlib.pyplot  # noqa: F401  (what a run imports lazily, so "before a run" is after imports)

    import analysis.checkin.signals
    import analysis.checkin.witness_check
    import analysis.ingest  # noqa: E401, F401
    import analysis.robot
    import analysis.schema.reducers  # noqa: E401, F401

    runwork.process_run = probed_process_run  # bound when the check-in starts (fork inherits it)
    out = Path(tempfile.mkdtemp(prefix="bench-scale-mem-"))
    os.environ["BENCH_PROBE_FILE"] = str(out / "probe.jsonl")
    try:
        t = time.perf_counter()
        res = run_checkin(DEMO_TEMPLATE, logs=logs, out=out / "c", cache_dir=False, jobs=jobs, progress=False)
        dt = time.perf_counter() - t
        peaks = [json.loads(x) for x in (out / "probe.jsonl").read_text().splitlines()]
    finally:
        shutil.rmtree(out, ignore_errors=True)
    size = sum(Path(r.log).stat().st_size for r in res.runs)
    print(json.dumps({"runs": len(res.runs), "log_bytes": size, "seconds": dt, "samples": max(r.samples for r in res.runs),
                      "worker_peak_kb": max(p["peak_kb"] for p in peaks),
                      "worker_before_kb": max(p["rss_before_kb"] for p in peaks),
                      "workers": len({p["pid"] for p in peaks}), "parent_peak_kb": _status_kb("VmHWM")}))


def probe(logs: Path, jobs: int = 2) -> dict[str, Any]:
    out = subprocess.run([sys.executable, __file__, "--memory-probe", str(logs), "--jobs", str(jobs)],
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def part_memory(quick: bool) -> None:
    mib = 1024.0
    length = 1.0 if quick else 4.0
    rate = 10.0 if quick else None
    duration = 20.0 if quick else load_campaign(DEFAULT_CAMPAIGN).duration
    variants = QUICK_VARIANTS if quick else None
    base = campaign_logs(f"len{length:g}x", duration=duration * length, rate=rate, variants=variants)
    files = find_logs(base, "*.mcap").logs
    print(f"\n## memory (a): campaign grows in runs, {duration * length:.0f} s missions, jobs=2, cache off, "
          "each check-in in a fresh process", flush=True)
    print("| campaign | runs | logs total (MiB) | worker peak during a run (MiB) | worker RSS before a run (MiB) "
          "| parent peak (MiB) | logs total / worker peak | time (s) |\n|---|---:|---:|---:|---:|---:|---:|---:|")
    for k in ((1, 2) if quick else (1, 2, 4, 8)):
        r = probe(linked(f"mem_{base.name}_x{k}", files * k))
        print(f"| {k}x | {r['runs']} | {r['log_bytes'] / mib**2:.0f} | {r['worker_peak_kb'] / mib:.0f} | "
              f"{r['worker_before_kb'] / mib:.0f} | {r['parent_peak_kb'] / mib:.0f} | "
              f"{r['log_bytes'] / 1024 / r['worker_peak_kb']:.1f} | {r['seconds']:.1f} |", flush=True)
    print("\n## memory (b): one run (incumbent) grows in mission length, jobs=1 (the run in this process)", flush=True)
    print("| mission | samples | log (MiB) | peak during the run (MiB) | RSS before (MiB) | peak - before (MiB) "
          "|\n|---|---:|---:|---:|---:|---:|")
    for k in ((1, 2) if quick else (1, 2, 4, 8, 16)):
        logs = campaign_logs(f"incumbent_len{k}x" + ("_quick" if quick else ""), duration=duration * k, rate=rate,
                             variants=["incumbent"])
        r = probe(logs, jobs=1)
        print(f"| {duration * k:.0f} s | {r['samples']} | {r['log_bytes'] / mib**2:.1f} | {r['worker_peak_kb'] / mib:.0f} | "
              f"{r['worker_before_kb'] / mib:.0f} | {(r['worker_peak_kb'] - r['worker_before_kb']) / mib:.0f} |", flush=True)


# --- main -----------------------------------------------------------------------------

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=20, help="seeds per variant of the Monte-Carlo campaign")
    ap.add_argument("--parts", default="dask,seeds,memory")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--memory-probe", metavar="LOGS", help=argparse.SUPPRESS)
    ap.add_argument("--jobs", type=int, default=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_probe:
        memory_probe(args.memory_probe, args.jobs)
        return
    parts = set(args.parts.split(","))
    repeats = 1 if args.quick else args.repeats
    load = os.getloadavg()
    print(f"cores={os.cpu_count()} repeats={repeats} load average at start {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
          flush=True)
    if parts & {"dask", "seeds"}:
        if args.quick:
            mc = campaign_logs("mc_quick", duration=20.0, rate=10.0, seeds=2, variants=QUICK_VARIANTS)
        else:
            mc = campaign_logs(f"mc_9x{args.seeds}", seeds=args.seeds)
        if "dask" in parts:
            part_dask(mc, repeats)
        if "seeds" in parts:
            seeds = [1, 2] if args.quick else [s for s in (1, 5, 10, 20) if s <= args.seeds]
            part_seeds(mc, seeds, repeats)
    if "memory" in parts:
        part_memory(args.quick)
    print(f"\nload average at end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
