"""``checkin adjudicate CHECKIN_DIR [--template FILE | --claims FILE] [--dry-run] [--fail-on-reject] [--junit FILE]
[--summary FILE]``: every claim's verdict, recorded in the day's ledgers (or, with ``--dry-run``, only
printed); the check-in's page, when it has one, is rewritten with them."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.adjudication import verdict_text
from analysis.cli import EXIT_INCOMPLETE, EXIT_OK, outputs
from analysis.contract.folder import load_checkin
from analysis.contract.layout import CheckinPaths
from analysis.errors import CheckinError
from analysis.project import project_of
from analysis.publish.page import PAGE
from analysis.report.claims import REJECT, adjudicate, claims_source


def main(args: argparse.Namespace) -> int:
    folder = Path(args.checkin_dir)
    claims = Path(args.claims) if args.claims else None
    template = Path(args.template) if args.template else None
    said = claims_source(load_checkin(folder, verify_figures=False), claims_file=claims, template=template).said
    print(f"checkin adjudicate: {said}", file=sys.stderr)  # which claims: a note, not a verdict
    project = project_of(folder)  # the ledgers, verdicts.json and the page name its git commit
    verdicts = adjudicate(folder, claims_file=claims, template=template, dry_run=args.dry_run, project=project.root)
    if not verdicts:
        print(f"{args.checkin_dir}: no claims declared")
    for v in verdicts:
        print(f"{v.claim_id}: {v.verdict}: {verdict_text(v)}")
    code = EXIT_OK
    if args.dry_run:
        print("dry run: nothing recorded (CLAIMS.md, claims.jsonl, verdicts.json and the page are as they were)")
    elif (CheckinPaths(folder).folder / PAGE).is_file():  # the page shows the verdicts just recorded
        try:
            outputs.page(folder, wiki=project.wiki, project=project.root)
        except CheckinError as err:  # the verdicts are recorded: say so, exit 1, keep going
            print(f"checkin adjudicate: the page was not rewritten: {err}", file=sys.stderr)
            code = EXIT_INCOMPLETE
    for path in outputs.ci_outputs(args, folder, verdicts):
        print(f"wrote {path}")
    if args.fail_on_reject and any(v.verdict == REJECT for v in verdicts):
        return EXIT_INCOMPLETE
    return code
