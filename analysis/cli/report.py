"""``checkin report CHECKIN_DIR [--no-pdf] [--html]``: the LaTeX run report, compiled to PDF, and
with ``--html`` the check-in's page (index.html), rebuilt from the folder alone."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cli import outputs
from analysis.project import project_of
from analysis.report.latex import write_report


def main(args: argparse.Namespace) -> int:
    folder = Path(args.checkin_dir)
    project = project_of(folder)  # the report's and the page's provenance name its git commit
    result = write_report(folder, pdf=not args.no_pdf, project=project.root)
    print(f"wrote {result.tex_path}")
    if result.pdf_path is not None:
        print(f"wrote {result.pdf_path}")
    else:
        print(f"PDF skipped: {result.pdf_skipped_reason}", file=sys.stderr)
    if args.html:
        print(f"wrote {outputs.page(folder, report_pdf=result.pdf_path, wiki=project.wiki, project=project.root)}")
    return 0
