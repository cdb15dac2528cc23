"""Benchmark of the demo simulator: the default campaign end to end, and the log encoder.

Measures, on this machine, in one run of the script:

1. the default demo campaign (9 runs, the campaign's duration and rate) with
   ``simulate_campaign(jobs=cores)`` against the serial baseline ``jobs=1``: wall time
   medians, control steps per second, the ratio;
2. one run's split: simulating (controller + plant + witnesses) vs encoding its MCAP;
3. the encoder: numpy structured-array CDR batches + ``mcap.writer.Writer`` (ours) against
   the mcap-ros2-support dict writer (``mcap_ros2.writer.Writer.write_message``) on the same
   run's fixed-size topics: medians and the ratio.

    .venv/bin/python bench/bench_simulate.py --repeats 3
"""
from __future__ import annotations

import argparse
import io
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchutil import median_time  # noqa: E402
from mcap_ros2.writer import Writer as Ros2Writer  # noqa: E402

from analysis.demo import cdr  # noqa: E402
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign  # noqa: E402
from analysis.demo.config import load_campaign  # noqa: E402
from analysis.demo.mcapio import TOPICS, encode_run, time_ns, topic_columns  # noqa: E402
from analysis.demo.simulate import simulate_run  # noqa: E402


def campaign_wall(jobs: int) -> float:
    out = Path(tempfile.mkdtemp(prefix="bench-sim-"))
    t = time.perf_counter()
    simulate_campaign(DEFAULT_CAMPAIGN, out, jobs=jobs, progress=False)
    dt = time.perf_counter() - t
    shutil.rmtree(out, ignore_errors=True)
    return dt


def dict_writer_encode(result) -> bytes:
    """The baseline: every message as a dict through mcap-ros2-support's writer."""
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


def ours_fixed_topics(result) -> int:
    """Our batch encoding of the same fixed-size topics (payloads only, no container)."""
    return sum(len(cdr.encode_batch(TOPICS[t], c, result.n)) for t, c in topic_columns(result).items())




def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    camp = load_campaign(DEFAULT_CAMPAIGN)
    specs = camp.runs()
    steps = sum(int(round(s.params["mission.duration"] * s.params["mission.rate"])) for s in specs)
    print(f"cores={cores} repeats={args.repeats} runs={len(specs)} duration={camp.duration:g}s rate={camp.rate:g}Hz "
          f"steps={steps}", flush=True)

    pars, sers = [], []
    for _ in range(args.repeats):    # interleaved, so both see the same machine load
        pars.append(campaign_wall(cores))
        sers.append(campaign_wall(1))
    par, ser = statistics.median(pars), statistics.median(sers)
    print(f"campaign jobs={cores}: {par:.2f} s ({steps / par:.0f} steps/s, range {min(pars):.2f}-{max(pars):.2f})   "
          f"jobs=1: {ser:.2f} s ({steps / ser:.0f} steps/s, range {min(sers):.2f}-{max(sers):.2f})   "
          f"speed-up {ser / par:.2f}x", flush=True)

    spec = next(s for s in specs if s.variant == "low_onset")
    sim = median_time(lambda: simulate_run(spec.params, spec.seed), args.repeats)
    result = simulate_run(spec.params, spec.seed)
    enc = median_time(lambda: encode_run(result, spec), args.repeats)
    print(f"one run ({result.n} steps): simulate {sim:.3f} s ({result.n / sim:.0f} steps/s), "
          f"encode MCAP {enc:.3f} s", flush=True)

    ours = median_time(lambda: ours_fixed_topics(result), args.repeats)
    base = median_time(lambda: dict_writer_encode(result), args.repeats)
    n_msgs = result.n * 5
    print(f"encode 5 fixed topics ({n_msgs} msgs): numpy batch {ours * 1e3:.1f} ms, "
          f"mcap-ros2 dict writer {base * 1e3:.0f} ms, ratio {base / ours:.0f}x "
          f"(whole MCAP incl. container: {enc * 1e3:.0f} ms, {base / enc:.1f}x faster than the dict writer)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
