"""Calibration of the decision rule: interval coverage, false-accept rate, power, power curve.

    .venv/bin/python bench/bench_calibration.py [--claims 10000] [--reps 200000] [--figure docs/power_curve.png]
                                                [--simulator] [--jobs 2]

Simulated campaigns (tests/inference/calibration_battery.py: the demo's noise model, paired
by seed or flown on different seeds) through analysis.inference and the rule itself
(analysis.adjudication.judge_improvement), at ten times the test suite's counts:

  coverage     the 95 % interval of the improvement at n = 3, 5, 10 runs per side: paired,
               unpaired (equal and unequal variances, unequal runs), normal and skewed noise
  acceptance   claims "improves by at least min_effect (5 %)" ACCEPTed, for true improvements
               of 0 (A/A), 0.5, 0.99, 1, 1.5, 2 and 3 x min_effect, at 3, 5, 10 seeds
  power curve  docs/power_curve.png: P(ACCEPT) against the true improvement for 2-20 seeds per
               side (the analytic noncentral t, the Monte Carlo on top), and the improvement
               five, ten, twenty seeds accept with 80 % power at several noise levels

--simulator also flies a handful of claims through the real simulator and the whole check-in
(`checkin simulate` into a temp folder, `checkin run` with a copy of the demo template carrying
these claims, the claims judged): A/A on other seeds, A/A on the same seeds, the EE position
gain x1.001 and x0.999 (negligible), and the low onset's pe_median (a real improvement).
Prints markdown tables for docs/calibration.md and BENCHMARKS.md.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "inference"))

from calibration_battery import MIN_EFFECT, REFERENCE, Noise, accept_rate, coverage, skewed  # noqa: E402

from analysis.inference import decision_power, runs_needed  # noqa: E402

EXE = ROOT / ".venv" / "bin" / "checkin"


def coverage_table(rng: np.random.Generator, reps: int) -> list[str]:
    cases = [("paired, normal", {"paired": True}), ("paired, skewed", {"paired": True, "draw": skewed}),
             ("unpaired, normal", {"paired": False}), ("unpaired, skewed", {"paired": False, "draw": skewed}),
             ("unpaired, sd 3x on one side", {"paired": False, "own_ratio": 3.0}),
             ("unpaired, n vs 2n runs", {"paired": False, "n_inc": None})]
    out = ["| interval (95 %) | n = 3 | n = 5 | n = 10 |", "|---|---:|---:|---:|"]
    for name, kw in cases:
        cells = []
        for n in (3, 5, 10):
            args = dict(kw)
            if "n_inc" in args:
                args["n_inc"] = 2 * n
            cells.append(f"{coverage(rng, reps, n, **args):.2%}")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


EFFECTS = (0.0, 0.5, 0.99, 1.0, 1.5, 2.0, 3.0)


def acceptance_table(rng: np.random.Generator, claims: int) -> list[str]:
    out = ["| true improvement (x min_effect) | " + " | ".join(f"{'paired' if p else 'unpaired'} n = {n}"
                                                         for p, n in ((True, 3), (True, 5), (True, 10), (False, 5), (False, 10)))
           + " |", "|---|" + "---:|" * 5]
    for e in EFFECTS:
        cells = [f"{accept_rate(rng, claims, n, e * MIN_EFFECT, paired=p):.1%}"
                 for p, n in ((True, 3), (True, 5), (True, 10), (False, 5), (False, 10))]
        label = {0.0: "0 (A/A)", 0.99: "0.99 (negligible)"}.get(e, f"{e:g}")
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return out


def power_figure(path: Path, rng: np.random.Generator, claims: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9.0, 3.8), constrained_layout=True)
    effects = np.linspace(0.0, 3.0, 121)
    sd = REFERENCE.paired_sd
    colours = {3: "#e69f00", 5: "#000000", 10: "#0072b2", 20: "#009e73"}
    for n, colour in colours.items():
        p = decision_power(effects * MIN_EFFECT, MIN_EFFECT, (sd,), n, paired=True)
        p = np.where(effects > 1.0, p, 0.0)  # below min_effect the rule never accepts: the other side
        left.plot(effects, p, color=colour, lw=2.0 if n == 5 else 1.3,
                  label=f"{n} seeds per side" + (" (the default)" if n == 5 else ""))
    marks = (0.0, 0.5, 0.99, 1.5, 2.0, 2.5, 3.0)
    sim = [accept_rate(rng, claims, 5, e * MIN_EFFECT, paired=True) for e in marks]
    left.plot(marks, sim, "o", mfc="white", mec="black", ms=6, label="5 seeds: simulated claims")
    left.axvline(1.0, color="#d55e00", ls="--", lw=1.0)
    left.axhline(0.8, color="0.6", ls=":", lw=1.0)
    left.axhline(0.025, color="0.6", ls=":", lw=1.0)
    left.text(1.04, 0.6, "min_effect", color="#d55e00", fontsize=8, rotation=90)
    left.set_xlabel("true improvement [x min_effect]")
    left.set_ylabel("P(ACCEPT)")
    left.set_title(f"P(ACCEPT), paired by seed; a seed's difference has sd {sd / MIN_EFFECT:.1f} x min_effect", fontsize=9)
    left.set_ylim(-0.02, 1.02)
    left.legend(fontsize=7.5, loc="lower right")
    left.grid(alpha=0.3)

    seeds = np.arange(3, 31)

    def detected(spread: tuple[float, ...], paired: bool) -> list[float]:
        """The smallest true improvement accepted with 80 % power at each number of seeds."""
        out = []
        for n in seeds:
            lo, hi = MIN_EFFECT, 20 * MIN_EFFECT
            if float(decision_power(hi, MIN_EFFECT, spread, n, paired=paired)) < 0.8:
                out.append(np.nan)
                continue
            for _ in range(40):
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if float(decision_power(mid, MIN_EFFECT, spread, n, paired=paired)) < 0.8 else (lo, mid)
            out.append(hi / MIN_EFFECT)
        return out

    for ratio, style in ((0.25, ":"), (0.5, "-"), (1.0, "--")):
        right.plot(seeds, detected((ratio * MIN_EFFECT,), True), style, color="#0072b2", lw=2.0 if ratio == 0.5 else 1.3,
                   label=f"same seeds: a seed's difference sd {ratio:g} x min_effect")
    per_side = math.hypot(REFERENCE.common, REFERENCE.own)
    right.plot(seeds, detected((per_side, per_side), False), "-", color="#d55e00",
               label=f"different seeds (Welch): each run sd {per_side / MIN_EFFECT:.1f} x min_effect")
    right.axhline(2.0, color="0.6", ls=":", lw=1.0)
    right.axvline(5, color="0.6", ls=":", lw=1.0)
    right.set_xlabel("seeds per side")
    right.set_ylabel("improvement accepted 80 % [x min_effect]")
    right.set_title("the improvement a campaign detects (80 % power)", fontsize=9)
    right.set_ylim(1.0, 6.0)
    right.legend(fontsize=7, loc="upper right", title="at the reference noise: solid", title_fontsize=7)
    right.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


SIM_CLAIMS = """
claims:
  - id: aa_other_seeds
    description: "A/A: the incumbent flown on seeds 100-104, relabelled, against itself on 0-4 (unpaired)"
    candidate: incumbent_again
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
      - {metric: pe_p99, direction: lower}
  - id: aa_same_seeds
    description: "A/A on the same seeds: identical runs"
    candidate: incumbent_twin
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
  - id: gain_up_negligible
    description: "EE position gain x1.001 improves pe_median"
    candidate: gain_1p001
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
  - id: gain_down_negligible
    description: "EE position gain x0.999 improves pe_median"
    candidate: gain_0p999
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
  - id: low_onset_pe_median
    description: "the low onset improves pe_median (real, -31 %; no gates: the improvement alone)"
    candidate: low_onset
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
"""


def simulator_claims(jobs: int, seeds: int) -> list[str]:
    import yaml

    work = Path(tempfile.mkdtemp(prefix="calibration-sim-"))
    (work / ".checkin").mkdir()
    camp = yaml.safe_load((ROOT / "analysis_YAMLs" / "campaigns" / "demo.yaml").read_text())
    gain = float(camp["base"]["controller"]["ee"]["position"]["gain"])  # the campaign's own: x1.001 is negligible
    camp["variants"] = {"incumbent": {}, "incumbent_twin": {}, "incumbent_again": {}, "low_onset": camp["variants"]["low_onset"],
                        "gain_1p001": {"controller.ee.position.gain": gain * 1.001},
                        "gain_0p999": {"controller.ee.position.gain": gain * 0.999}}
    campaign = work / "campaign.yaml"
    campaign.write_text(yaml.safe_dump(camp, sort_keys=False))
    logs = work / "logs"
    t0 = time.perf_counter()
    base = [str(EXE), "simulate", str(campaign), "--out", str(logs), "--seeds", str(seeds), "--jobs", str(jobs)]
    subprocess.run([*base, "--variants", "incumbent", "incumbent_twin", "low_onset", "gain_1p001", "gain_0p999"],
                   check=True, capture_output=True)
    subprocess.run([*base, "--variants", "incumbent_again", "--first-seed", "100"], check=True, capture_output=True)
    text = (ROOT / "analysis_YAMLs" / "templates" / "checkin.yaml").read_text()
    template = work / "checkin.yaml"
    template.write_text(text[:text.index("\nclaims:")] + "\n" + SIM_CLAIMS)
    out = work / "checkin"
    subprocess.run([str(EXE), "run", str(template), "--logs", str(logs), "--out", str(out), "--jobs", str(jobs),
                    "--project", str(work)], check=True, capture_output=True)
    subprocess.run([str(EXE), "adjudicate", str(out)], check=True, capture_output=True)
    seconds = time.perf_counter() - t0
    doc = json.loads((out / "verdicts.json").read_text())
    rows = [f"Through the simulator ({seeds} seeds per variant, {seconds:.0f} s):", "",
            "| claim | verdict | improvement interval(s) [m] | method | min_effect |", "|---|---|---|---|---|"]
    for v in doc["verdicts"]:
        cis = "; ".join(f"{i['metric']} [{i['ci'][0]:.3g}, {i['ci'][1]:.3g}]" if i["ci"] else f"{i['metric']} -"
                        for i in v["improvements"])
        methods = ", ".join(sorted({i["method"] or "-" for i in v["improvements"]}))
        effects = ", ".join(f"{i['min_effect']:.3g}" for i in v["improvements"] if i["min_effect"] is not None)
        rows.append(f"| `{v['claim_id']}` | {v['verdict']} | {cis} | {methods} | {effects} |")
    import shutil

    shutil.rmtree(work, ignore_errors=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--claims", type=int, default=10_000, help="simulated claims per acceptance cell")
    ap.add_argument("--reps", type=int, default=200_000, help="simulated campaigns per coverage cell")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "power_curve.png")
    ap.add_argument("--simulator", action="store_true", help="also judge a handful of claims through the real simulator")
    ap.add_argument("--seeds", type=int, default=5, help="seeds per variant through the simulator")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    rng = np.random.default_rng(2026)
    t0 = time.perf_counter()
    print(f"reference noise: paired difference sd {REFERENCE.paired_sd:.3g} ({REFERENCE.paired_sd / MIN_EFFECT:.2g} x "
          f"min_effect {MIN_EFFECT:g}), seed-common sd {REFERENCE.common:.3g}; {args.reps} campaigns per coverage cell, "
          f"{args.claims} claims per acceptance cell")
    print()
    print("\n".join(coverage_table(rng, args.reps)))
    print()
    print("\n".join(acceptance_table(rng, args.claims)))
    print()
    analytic = float(decision_power(2 * MIN_EFFECT, MIN_EFFECT, (REFERENCE.paired_sd,), 5, paired=True))
    print(f"power at 2 x min_effect, 5 seeds paired: analytic (noncentral t) {analytic:.1%}")
    for ratio in (0.25, 0.5, 0.6, 1.0):
        noise = Noise(ratio * MIN_EFFECT / math.sqrt(2), REFERENCE.common)
        n = runs_needed(2 * MIN_EFFECT, MIN_EFFECT, (noise.paired_sd,), paired=True, at_least=3)
        rate = accept_rate(rng, args.claims // 5, 5, 2 * MIN_EFFECT, paired=True, noise=noise)
        print(f"  paired difference sd {ratio:g} x min_effect: 5 seeds accept 2 x min_effect {rate:.1%}; "
              f"80 % power from {n} seeds")
    power_figure(args.figure, rng, args.claims // 5)
    print(f"figure: {args.figure} ({time.perf_counter() - t0:.0f} s in all)")
    if args.simulator:
        print()
        print("\n".join(simulator_claims(args.jobs, args.seeds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
