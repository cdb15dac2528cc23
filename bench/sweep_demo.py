"""Sweep the demo mission's geometry and weights: does it still tell the damping-onset story?

For every combination of the given overrides, fly the four regime variants (incumbent,
low_onset, incumbent_off, low_onset_off) on the chosen seeds and print, per seed, the
operational-window numbers and issue 22's targets (docs/demo_mission.md, "The numbers it
produces"): tracking >= 25 % better, both witnesses collapsing >= 1000x, >= 80 % of the window
below the 0.025 floor, reach +4 cm, coverage below 0.99, z_b doubled; off, the incumbent >= 30 %
below the floor, the low onset <= 10 %, tracking no worse. Plain numpy on the simulator's arrays.

    .venv/bin/python bench/sweep_demo.py mission.target='[[0.915,-0.25,-0.305],[1.031,-0.25,-0.499]]' \
        controller.ee.position.gain='[1.0,1.5]' --seeds 3 --first-seed 10 --rate 25 --jobs 2
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from analysis.demo.campaign import DEFAULT_CAMPAIGN  # noqa: E402
from analysis.demo.config import load_campaign  # noqa: E402
from analysis.demo.simulate import simulate_runs  # noqa: E402

SAFETY_FLOOR = 0.025
REGIMES = ("incumbent", "low_onset", "incumbent_off", "low_onset_off")


def metrics(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    op = arrays["phase"] == 1
    pe = np.linalg.norm(arrays["ee_position"] - arrays["ee_position_ref"], axis=1)[op]
    sj = arrays["s_min_j"][op]
    return {"pe_p99": float(np.percentile(pe, 99)), "pe_median": float(np.median(pe)),
            "s_min_J_min": float(sj.min()), "s_min_G_min": float(arrays["s_min_g"][op].min()),
            "frac_below": float(np.mean(sj < SAFETY_FLOOR)),
            "reach_p99": float(np.percentile(arrays["reach"][op], 99)),
            "coverage": float(arrays["target_in_fov"][op].mean()),
            "z_b_p99": float(np.percentile(arrays["z_b"][op], 99))}


def targets(m: dict[str, dict[str, float]]) -> dict[str, tuple[float, bool]]:
    """Issue 22's targets on one seed's four regime runs: name -> (value, met)."""
    inc, low, inc_off, low_off = (m[v] for v in REGIMES)
    tiny = 1e-300
    checks = {
        "pe_p99 gain": (1 - low["pe_p99"] / inc["pe_p99"], lambda x: x >= 0.25),
        "pe_median gain": (1 - low["pe_median"] / inc["pe_median"], lambda x: x >= 0.25),
        "s_min_J x": (inc["s_min_J_min"] / max(low["s_min_J_min"], tiny), lambda x: x >= 1000),
        "s_min_G x": (inc["s_min_G_min"] / max(low["s_min_G_min"], tiny), lambda x: x >= 1000),
        "below floor": (low["frac_below"], lambda x: x >= 0.8),
        "reach +m": (low["reach_p99"] - inc["reach_p99"], lambda x: x >= 0.04),
        "coverage": (low["coverage"], lambda x: x < 0.99),
        "z_b x": (low["z_b_p99"] / max(inc["z_b_p99"], tiny), lambda x: x >= 2),
        "off inc below": (inc_off["frac_below"], lambda x: x >= 0.3),
        "off low below": (low_off["frac_below"], lambda x: x <= 0.1),
        "off pe_median gain": (1 - low_off["pe_median"] / inc_off["pe_median"], lambda x: x >= 0),
    }
    return {k: (v, bool(ok(v))) for k, (v, ok) in checks.items()}


def batch(jobs: list[tuple[str, dict, dict, int]]) -> list[tuple[str, dict, int, dict]]:
    """Fly a worker's share of the sweep in lockstep (analysis.demo.simulate.simulate_runs)."""
    results = simulate_runs([(params, seed) for _, params, _, seed in jobs])
    return [(variant, combo, seed, metrics(r.arrays)) for (variant, _, combo, seed), r in zip(jobs, results, strict=True)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("overrides", nargs="*", help="key=JSON list of values to sweep")
    ap.add_argument("--campaign", default=str(DEFAULT_CAMPAIGN))
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--rate", type=float, help="override mission.rate (default: the campaign's)")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    camp = load_campaign(args.campaign)
    grid = {k: json.loads(v) for k, v in (o.split("=", 1) for o in args.overrides)}
    combos = [dict(zip(grid, vals, strict=True)) for vals in itertools.product(*grid.values())] or [{}]
    rate = {} if args.rate is None else {"mission.rate": args.rate}
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    jobs = [(v, {**camp.params(v), **c, **rate}, c, s) for c in combos for s in seeds for v in REGIMES]
    size = max(1, -(-len(jobs) // max(args.jobs, 1)))
    parts = [jobs[i:i + size] for i in range(0, len(jobs), size)]
    with Pool(args.jobs) as pool:
        results = [r for part in pool.map(batch, parts) for r in part]
    by: dict[tuple[str, int], dict[str, dict[str, float]]] = {}
    for variant, combo, seed, m in results:
        by.setdefault((json.dumps(combo), seed), {})[variant] = m
    for (combo, seed), runs in by.items():
        met = targets(runs)
        print(f"{combo} seed {seed}: {sum(ok for _, ok in met.values())}/{len(met)} targets")
        for variant in REGIMES:
            print(f"  {variant:14s} " + " ".join(f"{k} {v:.3g}" for k, v in runs[variant].items()))
        print("  " + ", ".join(f"{k} {v:.3g}{'' if ok else ' (missed)'}" for k, (v, ok) in met.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
