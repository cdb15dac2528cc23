"""Verdict stability: a campaign flown with several sets of seeds, each checked in and judged.

    .venv/bin/python bench/bench_verdict_stability.py [--sets 0:5 5:5 ...] [--campaign C] [--template T]
                                                      [--out DIR] [--jobs N] [--keep]

Each set ``FIRST:COUNT`` is flown with ``checkin simulate CAMPAIGN --seeds COUNT --first-seed
FIRST`` into its own folder, checked in with ``checkin run TEMPLATE --logs ...`` and its claims
judged (``checkin adjudicate``). Default: the demo campaign and template, ten sets of five seeds
(0-4, 5-9, ..., 45-49). Prints each claim's verdict per set, its most common verdict and in how
many sets it was given; the issue's bar is the same verdict in >= 9 of 10.
"""
from __future__ import annotations

import argparse
import collections
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXE = ROOT / ".venv" / "bin" / "checkin"


def parse_set(text: str) -> tuple[int, int]:
    first, _, count = text.partition(":")
    return int(first), int(count or 5)


def fly(campaign: Path, template: Path, work: Path, first: int, count: int, jobs: int) -> dict[str, str]:
    """One seed set, flown, checked in and adjudicated: claim id -> verdict."""
    logs, out = work / f"set_{first}" / "logs", work / f"set_{first}" / "checkin"
    subprocess.run([str(EXE), "simulate", str(campaign), "--out", str(logs), "--seeds", str(count), "--first-seed",
                    str(first), "--jobs", str(jobs)], check=True, capture_output=True)
    subprocess.run([str(EXE), "run", str(template), "--logs", str(logs), "--out", str(out), "--jobs", str(jobs),
                    "--project", str(work)], check=True, capture_output=True)
    subprocess.run([str(EXE), "adjudicate", str(out)], check=True, capture_output=True)
    doc = json.loads((out / "verdicts.json").read_text())
    return {v["claim_id"]: v["verdict"] + (f" ({v['runs_needed']})" if v.get("runs_needed") else "") for v in doc["verdicts"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="+", default=[f"{5 * k}:5" for k in range(10)], metavar="FIRST:COUNT")
    ap.add_argument("--campaign", type=Path, default=ROOT / "analysis_YAMLs" / "campaigns" / "demo.yaml")
    ap.add_argument("--template", type=Path, default=ROOT / "analysis_YAMLs" / "templates" / "checkin.yaml")
    ap.add_argument("--out", type=Path, help="work folder (default: a temp folder, removed unless --keep)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", action="store_true")
    args = ap.parse_args()
    sets = [parse_set(s) for s in args.sets]
    work = args.out or Path(tempfile.mkdtemp(prefix="verdict-stability-"))
    work.mkdir(parents=True, exist_ok=True)
    (work / ".checkin").mkdir(exist_ok=True)  # the project: its cache stays in the work folder
    results: dict[tuple[int, int], dict[str, str]] = {}
    try:
        for first, count in sets:
            t0 = time.perf_counter()
            results[(first, count)] = fly(args.campaign, args.template, work, first, count, args.jobs)
            print(f"seeds {first}-{first + count - 1}: {time.perf_counter() - t0:.1f} s: "
                  + ", ".join(f"{c} {v}" for c, v in results[(first, count)].items()), file=sys.stderr)
    finally:
        if not args.keep and args.out is None:
            shutil.rmtree(work, ignore_errors=True)
    claims = list(dict.fromkeys(c for r in results.values() for c in r))
    print(f"campaign {args.campaign.name}, template {args.template.name}, {len(sets)} seed sets "
          f"({', '.join(f'{f}-{f + n - 1}' for f, n in sets)})")
    print()
    print("| claim | " + " | ".join(f"seeds {f}-{f + n - 1}" for f, n in sets) + " | most common | same in |")
    print("|---|" + "---|" * len(sets) + "---|---:|")
    stable = True
    for c in claims:
        verdicts = [results[s].get(c, "-") for s in sets]
        decisions = [v.split(" ")[0] for v in verdicts]
        top, count = collections.Counter(decisions).most_common(1)[0]
        stable &= count >= 0.9 * len(sets)
        print(f"| `{c}` | " + " | ".join(verdicts) + f" | {top} | {count} of {len(sets)} |")
    print()
    print("(a number after INCONCLUSIVE: the runs per side that would likely decide it)")
    print(f"every claim the same verdict in >= 90 % of the sets: {'yes' if stable else 'NO'}")
    return 0 if stable else 1


if __name__ == "__main__":
    raise SystemExit(main())
