"""Signals and reducers benchmark: alignment, derived signals, reducers, template loading.

    .venv/bin/python bench/bench_signals.py [--n 100000] [--repeats 7]

One thread (OMP/OPENBLAS/MKL = 1, set before numpy loads). In one run, on seeded synthetic data
(a clock at 100 Hz with N ticks; a source at 100 Hz shifted by 1 ms with 1% of its samples
dropped and 0.1% duplicated, shuffled slightly out of order):

  align previous / nearest      analysis.checkin.signals.align on (N,) and (N, 14) values
    baseline: pandas.merge_asof(direction="backward" / "nearest", tolerance=...) on the same
    data (after the sort it needs), the well-kept library way of doing the same join
  align linear                  against np.interp per column (no tolerance, no NaN handling)
  reducers                      every registered reducer on one (N,) signal with 1% NaN
    baseline: np.percentile on the finite samples (the cheapest statistic of the lot)
  evaluate_signals              the demo template's 28 signals from a dict-backed fetch
  load_template                 the demo template (parse + validate)

Prints medians, ratios against the baseline measured in the same run, and a markdown block
for BENCHMARKS.md.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from benchutil import median_time  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from analysis.checkin.signals import align, evaluate_signals  # noqa: E402
from analysis.schema.reducers import REDUCERS, reduce  # noqa: E402
from analysis.schema.template import load_template  # noqa: E402

MS = 1_000_000
DEMO = ROOT / "analysis_YAMLs" / "templates" / "checkin.yaml"




def source(n: int, rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    clock = np.arange(n, dtype=np.int64) * 10 * MS
    t = clock + MS
    keep = rng.random(n) > 0.01
    t = t[keep]
    dup = rng.choice(t.size, size=max(t.size // 1000, 1), replace=False)
    t = np.concatenate([t, t[dup]])
    order = np.argsort(t + rng.integers(-15, 15, size=t.size) * MS, kind="stable")  # slightly shuffled
    t = t[order]
    values = rng.normal(size=(t.size, k)) if k > 1 else rng.normal(size=t.size)
    return clock, t, values


def merge_asof(clock: np.ndarray, t: np.ndarray, values: np.ndarray, direction: str, tol: int) -> np.ndarray:
    cols = values.reshape(len(t), -1)
    right = pd.DataFrame(cols, columns=[f"v{i}" for i in range(cols.shape[1])])
    right.insert(0, "t", t)
    right = right.sort_values("t", kind="stable").drop_duplicates("t", keep="last")
    left = pd.DataFrame({"t": clock})
    out = pd.merge_asof(left, right, on="t", direction=direction, tolerance=tol)
    return out.iloc[:, 1:].to_numpy()


def interp_columns(clock: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    order = np.argsort(t, kind="stable")
    ts, vs = t[order], values[order].reshape(len(t), -1)
    last = np.concatenate([ts[1:] != ts[:-1], [True]])  # duplicates: the last written wins, as in align
    ts, vs = ts[last], vs[last]
    return np.stack([np.interp(clock, ts, vs[:, j]) for j in range(vs.shape[1])], axis=1)


def demo_fetch(template, n: int, rng: np.random.Generator):
    """A dict-backed fetch with every field the template needs, shaped like the demo logs."""
    widths = {"q": 14, "p_c": 3, "p_c_ref": 3, "v_c": 3, "v_c_ref": 3, "omega_b": 3, "position": 3,
              "position_ref": 3}
    t = np.arange(n, dtype=np.int64) * 10 * MS
    data: dict[str, dict[str, np.ndarray]] = {}
    for spec in template.signals.values():
        if spec.kind != "topic":
            continue
        arrays = data.setdefault(spec.topic, {"log_time_ns": t})
        k = widths.get(spec.field, 1)
        if spec.field == "target_in_fov":
            arrays[spec.field] = rng.random(n) > 0.1
        elif spec.field in ("phase", "tier"):
            arrays[spec.field] = (np.arange(n) * 3 // n).astype(np.uint8)
        else:
            arrays[spec.field] = rng.normal(size=(n, k)) if k > 1 else np.abs(rng.normal(size=n))
    data.setdefault(template.alignment.clock, {"log_time_ns": t})
    return lambda topic, fields: {"log_time_ns": data[topic]["log_time_ns"], **{f: data[topic][f] for f in fields}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="clock ticks (100 Hz)")
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    n, reps = args.n, args.repeats
    rng = np.random.default_rng(42)
    rows: list[tuple[str, float, str, float]] = []  # (what, ms, baseline, ratio base/ours)
    tol = 15 * MS

    for k in (1, 14):
        clock, t, v = source(n, rng, k)
        for method, direction in (("previous", "backward"), ("nearest", "nearest")):
            ours, _ = align(t, v, clock, method, tol)
            base = merge_asof(clock, t, v, direction, tol)
            assert np.allclose(ours.reshape(n, -1), base, equal_nan=True), f"{method} k={k} disagrees with merge_asof"
            t_ours = median_time(lambda: align(t, v, clock, method, tol), reps)
            t_base = median_time(lambda: merge_asof(clock, t, v, direction, tol), reps)
            rows.append((f"align {method}, (N, {k})", 1e3 * t_ours, "pandas.merge_asof", t_base / t_ours))
        ours, _ = align(t, v, clock, "linear", 10**12)
        assert np.allclose(ours.reshape(n, -1), interp_columns(clock, t, v)), "linear disagrees with np.interp"
        t_ours = median_time(lambda: align(t, v, clock, "linear", tol), reps)
        t_base = median_time(lambda: interp_columns(clock, t, v), reps)
        rows.append((f"align linear, (N, {k})", 1e3 * t_ours, "np.interp per column", t_base / t_ours))

    x = rng.normal(size=n)
    x[rng.random(n) < 0.01] = np.nan
    ts = np.arange(n) * 0.01
    params = {name: ({"floor": 0.0} if "floor" in spec.params else {}) for name, spec in REDUCERS.items()}
    x_cov = rng.random(n) > 0.3
    t_base = median_time(lambda: np.percentile(x[np.isfinite(x)], 99), reps)
    t_all = median_time(lambda: [reduce(r, x_cov if r == "coverage" else x, ts, params[r], "m") for r in REDUCERS], reps)
    rows.append((f"all {len(REDUCERS)} reducers, (N,)", 1e3 * t_all, "one np.percentile", t_base / t_all))
    t_p99 = median_time(lambda: reduce("p99", x, ts, {}, "m"), reps)
    rows.append(("reduce p99, (N,)", 1e3 * t_p99, "one np.percentile", t_base / t_p99))
    t_long = median_time(lambda: reduce("longest_below_s", x, ts, {"floor": 0.0}, "m"), reps)
    rows.append(("reduce longest_below_s, (N,)", 1e3 * t_long, "one np.percentile", t_base / t_long))

    if DEMO.is_file():
        template = load_template(DEMO)
        fetch = demo_fetch(template, n, rng)
        t_eval = median_time(lambda: evaluate_signals(template, fetch, source="bench"), reps)
        t_copy = median_time(lambda: [np.array(fetch(s.topic, [s.field])[s.field], dtype=float)
                                      for s in template.signals.values() if s.kind == "topic"], reps)
        rows.append((f"evaluate_signals demo ({len(template.signals)} signals)", 1e3 * t_eval,
                     "float copy of each field", t_copy / t_eval))
        t_load = median_time(lambda: load_template(DEMO), reps)
        rows.append(("load_template demo", 1e3 * t_load, "-", float("nan")))

    print(f"N = {n} clock ticks, repeats = {reps}, one thread, {os.cpu_count()} cores on the machine\n")
    print("| what | median (ms) | baseline | baseline time / ours |")
    print("|---|---:|---|---:|")
    for what, ms, base, ratio in rows:
        print(f"| {what} | {ms:.2f} | {base} | {'-' if ratio != ratio else f'{ratio:.2f}'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
