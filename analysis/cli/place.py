"""``checkin place CHECKIN_DIR [--wiki DIR]``: figures, numbers, verdicts and provenance into the
wiki's evidence blocks. A wiki without a block for the check-in gets nothing: the command says
how to add one (docs/wiki.md) and exits 1."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cli import EXIT_INCOMPLETE, EXIT_OK
from analysis.contract.folder import Checkin, load_checkin
from analysis.project import find_project
from analysis.report.placer import place


def block_hint(checkin: Checkin, wiki: Path) -> str:
    """A block to paste for this check-in: its experiment, first figure and summary metrics."""
    m = checkin.manifest
    figures = [f.name for f in m.figures if f.png][:1]
    names = checkin.metric_names
    metrics = [x for x in m.summary_metrics if x in names][:2] or names[:2]
    attrs = [f"id={m.experiment}_nightly"]
    if figures:
        attrs.append(f"figures={','.join(figures)}")
    if metrics:
        attrs.append(f"metrics={','.join(metrics)}")
    attrs.append(f"experiment={m.experiment}")
    return (f"no evidence block in the wiki's pages ({wiki}) asks for this check-in: nothing placed. Add one to a page "
            f"where the evidence should go (e.g. {wiki / (m.experiment + '.md')}), each marker on a line of its own:\n"
            f"  <!-- evidence:begin {' '.join(attrs)} -->\n  <!-- evidence:end -->\n"
            "then place again (attributes: docs/wiki.md).")


def main(args: argparse.Namespace) -> int:
    wiki = Path(args.wiki) if args.wiki else find_project(args.project).wiki
    res = place(Path(args.checkin_dir), wiki_dir=wiki)
    print(f"placed {len(res.blocks)} evidence block(s), {len(res.assets)} asset(s); {len(res.changed)} file(s) changed")
    for why in res.skipped:
        print(f"  not placed (left as it was): {why}", file=sys.stderr)
    for p in res.changed:
        print(f"  {p}")
    if not res.blocks and not res.skipped:
        print(f"checkin place: {block_hint(load_checkin(Path(args.checkin_dir)), wiki)}", file=sys.stderr)
        return EXIT_INCOMPLETE
    return EXIT_OK
