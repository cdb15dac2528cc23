"""Figure-drawing benchmark: the check-in's overlays at campaign scale (issue 15).

    .venv/bin/python bench/bench_figures.py [--seeds 1 20] [--duration 240] [--rate 50] [--repeats 3]

Times ``analysis.checkin.orchestrator.overlays.draw_overlays`` (every figure of the demo
template, PNG and PDF, zooms and the first page's copy included when the code draws them) on 9
variants x N seeds of synthetic demo-like traces (a variant's curve, a seed's noise and a
one-sample dip), after each run's trace was thinned the way the code's per-run worker thins it
(timed apart: it runs in the workers). Runs against whatever ``analysis`` is importable, so the
same script measures an older checkout: ``PYTHONPATH=/path/to/old/checkout python bench/...``.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the checkout this script is in

VARIANTS = ("incumbent", "floor_0p010", "floor_0p030", "floor_0p035", "floor_0p070", "incumbent_off", "low_onset",
            "low_onset_damping_1em3", "low_onset_off")


def _thin():
    """The per-run thinning of the code under test, and the trace type its RunResult holds."""
    try:
        from analysis.plots.envelope import envelope
        return envelope, "envelope (time buckets, min-max band)"
    except ImportError:  # before issue 13: min/max decimation
        from analysis.checkin.runwork import Trace
        from analysis.plots.overlay import decimate
        return (lambda t, y: Trace(*decimate(t, y))), "decimate (min/max, 4000 points)"


def results(seeds: int, duration: float, rate: float):
    from analysis.checkin.runwork import RunResult
    from analysis.contract.records import RunRecord
    from analysis.resources import DEMO_TEMPLATE
    from analysis.schema.template import load_template

    template = load_template(DEMO_TEMPLATE)
    thin, how = _thin()
    rng = np.random.default_rng(13)
    t = np.arange(0.0, duration, 1.0 / rate)
    spans = {"operational": ((0.2 * duration, 0.8 * duration),)}
    out, thin_s = [], 0.0
    for i, variant in enumerate(VARIANTS):
        base = 0.05 + 0.04 * np.sin(t / (7 + i)) + 0.01 * i
        for seed in range(seeds):
            series = {}
            for name in template.figures:
                y = np.abs(base * (1 + 0.05 * seed) + rng.normal(0, 0.003, t.size))
                y[int(t.size * (0.5 + 0.03 * i))] = 1e-6  # a one-sample collapse
                t0 = time.perf_counter()
                series[name] = thin(t, y)
                thin_s += time.perf_counter() - t0
            run = RunRecord(run=f"{variant}_s{seed}", variant=variant, seed=seed,
                            regime={"targeting": "off" if variant.endswith("_off") else "on"}, params={},
                            mission_id="m", log=f"/x/{variant}_s{seed}.mcap", sha256="0" * 64, status="ok")
            out.append(RunResult(run, (), series, spans))
    return template, out, thin_s / len(out), how


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 20])
    ap.add_argument("--duration", type=float, default=240.0)
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    import analysis
    from analysis.checkin.orchestrator.overlays import draw_overlays
    print(f"analysis from {Path(analysis.__file__).parent}")
    print("| variants x seeds | samples a run | per-run thinning | thinning a run (ms) | draw every figure (s, median) | figures |")
    print("|---|---:|---|---:|---:|---:|")
    for seeds in args.seeds:
        template, res, thin_s, how = results(seeds, args.duration, args.rate)
        times, n = [], 0
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                folder = Path(tmp) / "figures"
                folder.mkdir()
                t0 = time.perf_counter()
                n = len(draw_overlays(template, res, folder))
                times.append(time.perf_counter() - t0)
        print(f"| 9 x {seeds} | {int(args.duration * args.rate)} | {how} | {thin_s * 1e3:.2f} | "
              f"{statistics.median(times):.2f} | {n} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
