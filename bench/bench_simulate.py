"""Benchmark of the demo simulator: control steps per second, the campaign end to end, the encoder.

Measures, on this machine, in one run of the script, each figure against its baseline measured
in the same run (medians; the variants of a part interleaved so that they see the same load):

1. steps/s per core, in this process: the lockstep simulator (``simulate_runs``) on batches of
   1, 5 (one process's share of the demo campaign on 2 cores) and 9 runs, against the
   step-by-step simulator it replaced (``analysis.demo.reference.simulate_run_stepwise``, one
   60 s low-onset run), wall and CPU seconds;
2. the default demo campaign as the user runs it (``checkin simulate demo.yaml --out DIR``, a new
   interpreter: imports, simulation, encoding, writing), against the same command on the tree of
   a baseline commit (``--base``, default 0b0963b: the simulator before this work, checked out
   with ``git archive`` into a temp folder), ``--jobs 2`` and ``--jobs 1``; wall seconds and the
   CPU seconds of the process tree. Both trees fly this tree's campaign file (``--campaign`` for
   another), so they do the same work;
3. the floor: the LAPACK calls a run-step needs (both sites' SVDs, both witnesses), timed alone;
4. one run's MCAP: ``encode_run`` (array-built) against ``encode_run_writer`` (mcap's Writer,
   message by message) and the mcap-ros2-support dict writer (one dict per message) on the same
   run's five fixed-size topics.

    .venv/bin/python bench/bench_simulate.py --repeats 5
"""
from __future__ import annotations

import argparse
import io
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mcap_ros2.writer import Writer as Ros2Writer  # noqa: E402

from analysis.demo import cdr  # noqa: E402
from analysis.demo.campaign import DEFAULT_CAMPAIGN  # noqa: E402
from analysis.demo.config import load_campaign  # noqa: E402
from analysis.demo.mcapio import TOPICS, encode_run, encode_run_writer, time_ns, topic_columns  # noqa: E402
from analysis.demo.reference import simulate_run_stepwise  # noqa: E402
from analysis.demo.robot import breve  # noqa: E402
from analysis.demo.simulate import simulate_runs  # noqa: E402


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall, CPU) seconds of one call (CPU: this process)."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def cli_campaign(tree: Path, campaign: Path, expected: int, jobs: int) -> tuple[float, float]:
    """Wall and CPU seconds (the process and its children) of `checkin simulate CAMPAIGN` from ``tree``."""
    out = Path(tempfile.mkdtemp(prefix="bench-sim-")) / "demo"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "analysis.cli", "simulate", str(campaign),
                    "--out", str(out), "--jobs", str(jobs)], cwd=out.parent, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    n = len(list(out.glob("*.mcap")))
    shutil.rmtree(out.parent, ignore_errors=True)
    if n != expected:
        raise SystemExit(f"{tree}: the campaign wrote {n} logs, expected {expected}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def dict_writer_encode(result) -> bytes:
    """The first baseline of the encoder: every message as a dict through mcap-ros2-support."""
    buf = io.BytesIO()
    w = Ros2Writer(buf)
    t_ns = time_ns(result)
    cols = topic_columns(result)
    schemas = {topic: w.register_msgdef(TOPICS[topic], cdr.load_msg(TOPICS[topic]).schema_text) for topic in cols}
    lists = {topic: {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in c.items()} for topic, c in cols.items()}
    for k in range(result.n):
        for topic, c in lists.items():
            msg: dict = {}
            for name, values in c.items():
                head, _, leaf = name.rpartition(".")
                (msg.setdefault(head, {}) if head else msg)[leaf] = values[k]
            w.write_message(topic, schemas[topic], msg, log_time=int(t_ns[k]), publish_time=int(t_ns[k]))
    w.finish()
    return buf.getvalue()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--base", default="0b0963b", help="baseline commit for the campaign part")
    ap.add_argument("--parts", default="steps,floor,campaign,encode")
    ap.add_argument("--campaign", type=Path, default=DEFAULT_CAMPAIGN, help="the campaign both trees fly (part 2)")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    camp = load_campaign(DEFAULT_CAMPAIGN)
    specs = camp.runs()
    n = int(round(camp.duration * camp.rate))
    print(f"cores={os.cpu_count()} repeats={args.repeats} runs={len(specs)} {camp.duration:g} s at {camp.rate:g} Hz "
          f"({n} steps a run, {n * len(specs)} a campaign); load {load()}", flush=True)
    robot = breve()
    low = next(s for s in specs if s.variant == "low_onset")

    if "steps" in parts:
        rows: dict[str, list[tuple[float, float]]] = {"stepwise x1 (baseline)": [], "lockstep x1": [], "lockstep x5": [],
                                                      "lockstep x9": []}
        simulate_runs([(low.params, low.seed)], robot=robot)          # warm-up
        for _ in range(args.repeats):
            rows["stepwise x1 (baseline)"].append(timed(lambda: simulate_run_stepwise(low.params, low.seed, robot=robot)))
            for b in (1, 5, 9):
                batch = [(s.params, s.seed) for s in specs[:b]]
                rows[f"lockstep x{b}"].append(timed(lambda batch=batch: simulate_runs(batch, robot=robot)))
        base = med([c for _, c in rows["stepwise x1 (baseline)"]]) / n
        for name, xs in rows.items():
            b = 1 if "x1" in name else int(name.rsplit("x", 1)[1])
            wall, cpu = med([w for w, _ in xs]), med([c for _, c in xs])
            print(f"steps  {name:24s} wall {wall:6.2f} s  CPU {cpu:6.2f} s  {b * n / cpu:7.0f} steps/s per core (CPU)  "
                  f"{b * n / wall:7.0f} (wall)  x{base / (cpu / (b * n)):.1f} the baseline", flush=True)
        print(f"  load {load()}", flush=True)

    if "floor" in parts:
        # The LAPACK work a run-step cannot avoid while it stays bit for bit the step-by-step run:
        # the two sites' full SVDs at the measured q (stacked over a batch of 9) and the two
        # witnesses' singular values at the true q (stacked over a pass of 3000 steps).
        import numpy as np

        rng = np.random.default_rng(0)
        A, J = rng.standard_normal((9, 12, 13)), rng.standard_normal((9, 6, 7))
        G, W = rng.standard_normal((3000, 12, 13)), rng.standard_normal((3000, 6, 7))
        sites = med([timed(lambda: (np.linalg.svd(A, full_matrices=False), np.linalg.svd(J, full_matrices=False)))[1]
                     for _ in range(200)]) / 9
        witness = med([timed(lambda: (np.linalg.svd(G, compute_uv=False), np.linalg.svd(W, compute_uv=False)))[1]
                       for _ in range(args.repeats)]) / 3000
        print(f"floor  LAPACK per run-step: sites {sites * 1e6:.1f} us + witnesses {witness * 1e6:.1f} us = "
              f"{(sites + witness) * 1e6:.1f} us: at most {1 / (sites + witness):.0f} steps/s per core", flush=True)

    if "campaign" in parts:
        args.campaign = args.campaign.resolve()
        flown = load_campaign(args.campaign)
        expected = len(flown.variants) * flown.seeds
        print(f"campaign {args.campaign}: {expected} runs", flush=True)
        with tempfile.TemporaryDirectory(prefix="bench-base-") as tmp:
            base_tree = Path(tmp)
            archive = subprocess.run(["git", "archive", args.base], cwd=ROOT, capture_output=True, check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(base_tree)], input=archive, check=True)
            results: dict[str, list[tuple[float, float]]] = {}
            for _ in range(args.repeats):
                for jobs in (2, 1):
                    for label, tree in ((f"base {args.base}", base_tree), ("this tree", ROOT)):
                        results.setdefault(f"{label}, jobs={jobs}", []).append(
                            cli_campaign(tree, args.campaign, expected, jobs))
            for jobs in (2, 1):
                b = results[f"base {args.base}, jobs={jobs}"]
                t = results[f"this tree, jobs={jobs}"]
                for label, xs in ((f"base {args.base}", b), ("this tree", t)):
                    walls = [w for w, _ in xs]
                    print(f"campaign jobs={jobs} {label:16s} wall {med(walls):6.2f} s (range {min(walls):.2f}-{max(walls):.2f})  "
                          f"CPU {med([c for _, c in xs]):6.2f} s", flush=True)
                print(f"  jobs={jobs}: base / this tree = {med([w for w, _ in b]) / med([w for w, _ in t]):.1f}x wall, "
                      f"{med([c for _, c in b]) / med([c for _, c in t]):.1f}x CPU", flush=True)
        print(f"  load {load()}", flush=True)

    if "encode" in parts:
        result = simulate_runs([(low.params, low.seed)], robot=robot)[0]
        encode_run(result, low)                                         # warm-up (git commit lookup)
        enc: dict[str, list[tuple[float, float]]] = {"encode_run (arrays)": [], "encode_run_writer (mcap Writer)": [],
                                                     "mcap-ros2 dict writer, 5 fixed topics": []}
        for _ in range(args.repeats):
            enc["encode_run (arrays)"].append(timed(lambda: encode_run(result, low)))
            enc["encode_run_writer (mcap Writer)"].append(timed(lambda: encode_run_writer(result, low)))
            enc["mcap-ros2 dict writer, 5 fixed topics"].append(timed(lambda: dict_writer_encode(result)))
        ours = med([c for _, c in enc["encode_run (arrays)"]])
        for name, xs in enc.items():
            cpu = med([c for _, c in xs])
            print(f"encode {name:38s} CPU {cpu * 1e3:7.1f} ms  x{cpu / ours:.1f} ours", flush=True)
        print(f"  load {load()}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
