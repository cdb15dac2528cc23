"""``checkin wiki-check [--wiki DIR] [--checkin CHECKIN_DIR]``: exit 1 on any problem of the wiki's evidence."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cli import EXIT_INCOMPLETE, EXIT_OK
from analysis.project import find_project
from analysis.report.wiki_check import blocking, check_wiki


def main(args: argparse.Namespace) -> int:
    wiki = Path(args.wiki) if args.wiki else find_project(args.project).wiki
    found = check_wiki(wiki, checkin_dir=Path(args.checkin) if args.checkin else None)
    problems = blocking(found)
    for p in found:
        print(p if p.blocking else f"note: {p}")
    if problems:
        print(f"wiki-check: {len(problems)} problem(s)", file=sys.stderr)
        return EXIT_INCOMPLETE
    notes = len(found) - len(problems)
    print("wiki-check: OK" + (f" ({notes} note(s) above)" if notes else ""))
    return EXIT_OK
