"""``checkin report CHECKIN_DIR [--no-pdf] [--html]``: the LaTeX run report, compiled to PDF, and
with ``--html`` the check-in's page (index.html), rebuilt from the folder alone.

A report whose PDF does not compile is "done, but failing", as in the nightly: pdflatex's error
in one line, the source it refers to kept (``report.failed.tex`` and the log beside
``report.tex``), the page still written, exit 1. Bad input (a folder that is not a check-in) is
exit 2."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from analysis.cli import EXIT_INCOMPLETE, EXIT_OK, outputs
from analysis.project import project_of
from analysis.report.latex import CompileError, write_report


def main(args: argparse.Namespace) -> int:
    folder = Path(args.checkin_dir)
    project = project_of(folder)  # the report's and the page's provenance name its git commit
    code, pdf = EXIT_OK, None
    try:
        result = write_report(folder, pdf=not args.no_pdf, project=project.root)
    except CompileError as err:  # the .tex is written and kept: done, but failing
        print(f"checkin report: {err}", file=sys.stderr)
        if err.failed_tex is not None:
            print(f"wrote {err.failed_tex} (the PDF did not compile)")
        code = EXIT_INCOMPLETE
    else:
        print(f"wrote {result.tex_path}")
        if result.pdf_path is not None:
            print(f"wrote {result.pdf_path}")
        else:
            print(f"PDF skipped: {result.pdf_skipped_reason}", file=sys.stderr)
        pdf = result.pdf_path
    if args.html:
        print(f"wrote {outputs.page(folder, report_pdf=pdf, wiki=project.wiki, project=project.root)}")
    return code
