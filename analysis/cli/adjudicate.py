"""``checkin adjudicate CHECKIN_DIR [--claims FILE] [--fail-on-reject]``: every claim's verdict."""
from __future__ import annotations

import argparse
from pathlib import Path

from analysis.adjudication import verdict_text
from analysis.report.claims import REJECT, adjudicate


def main(args: argparse.Namespace) -> int:
    verdicts = adjudicate(Path(args.checkin_dir), claims_file=Path(args.claims) if args.claims else None)
    if not verdicts:
        print(f"{args.checkin_dir}: no claims declared")
    for v in verdicts:
        print(f"{v.claim_id}: {v.verdict}: {verdict_text(v)}")
    if args.fail_on_reject and any(v.verdict == REJECT for v in verdicts):
        return 1
    return 0
