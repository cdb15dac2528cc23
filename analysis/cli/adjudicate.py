"""``checkin adjudicate CHECKIN_DIR [--template FILE | --claims FILE] [--dry-run] [--fail-on-reject]``:
every claim's verdict, recorded in the day's ledgers (or, with ``--dry-run``, only printed)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.adjudication import verdict_text
from analysis.contract.folder import load_checkin
from analysis.report.claims import REJECT, adjudicate, claims_source


def main(args: argparse.Namespace) -> int:
    folder = Path(args.checkin_dir)
    claims = Path(args.claims) if args.claims else None
    template = Path(args.template) if args.template else None
    said = claims_source(load_checkin(folder, verify_figures=False), claims_file=claims, template=template).said
    print(f"checkin adjudicate: {said}", file=sys.stderr)  # which claims: a note, not a verdict
    verdicts = adjudicate(folder, claims_file=claims, template=template, dry_run=args.dry_run)
    if not verdicts:
        print(f"{args.checkin_dir}: no claims declared")
    for v in verdicts:
        print(f"{v.claim_id}: {v.verdict}: {verdict_text(v)}")
    if args.dry_run:
        print("dry run: nothing recorded (CLAIMS.md, claims.jsonl and verdicts.json are as they were)")
    if args.fail_on_reject and any(v.verdict == REJECT for v in verdicts):
        return 1
    return 0
