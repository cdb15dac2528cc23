"""``checkin adjudicate CHECKIN_DIR [--claims FILE] [--fail-on-reject] [--junit FILE] [--summary FILE]``:
every claim's verdict; the check-in's page, when it has one, is rewritten with them."""
from __future__ import annotations

import argparse
from pathlib import Path

from analysis.cli import outputs
from analysis.contract.layout import CheckinPaths
from analysis.project import find_project
from analysis.publish.page import PAGE
from analysis.report.claims import REJECT, adjudicate


def main(args: argparse.Namespace) -> int:
    folder = Path(args.checkin_dir)
    verdicts = adjudicate(folder, claims_file=Path(args.claims) if args.claims else None)
    if not verdicts:
        print(f"{args.checkin_dir}: no claims declared")
    for v in verdicts:
        print(f"{v.claim_id}: {v.verdict}: {'; '.join(v.reasons)}")
    if (CheckinPaths(folder).folder / PAGE).is_file():  # the page shows the verdicts just recorded
        outputs.page(folder, wiki=find_project().wiki)
    for path in outputs.ci_outputs(args, folder, verdicts):
        print(f"wrote {path}")
    if args.fail_on_reject and any(v.verdict == REJECT for v in verdicts):
        return 1
    return 0
