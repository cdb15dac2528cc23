"""``checkin simulate CAMPAIGN.yaml --out DIR``: a shipped simulator's campaign (the space
robot's inspection pass, or the arm's pick-and-place, as the campaign's ``simulator`` names)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cli.demo import simulate


def main(args: argparse.Namespace) -> int:
    out = Path(args.out)
    paths = simulate(Path(args.campaign), out, progress=sys.stderr.isatty(), duration=args.duration, rate=args.rate,
                     seeds=args.seeds, variants=args.variants, jobs=args.jobs, first_seed=args.first_seed)
    for p in paths:
        print(p)
    others = sorted(set(out.glob("*.mcap")) - {Path(p) for p in paths})
    if others:
        # not deleted (they are the user's), but a check-in over DIR would pick them up too
        print(f"checkin simulate: note: {out} also holds {len(others)} other log(s) this run did not write, "
              f"e.g. {others[0].name}", file=sys.stderr)
    return 0
