#!/usr/bin/env python3
"""Check the wiki's evidence against the latest metrics (same as `checkin wiki-check`).

Usage: validation/wiki_check.py [--wiki DIR] [--checkin CHECKIN_DIR]; exits 1 on a problem.
The work is done by analysis.report.wiki_check.check_wiki; this entry only wires the command line.
"""
from __future__ import annotations

import sys

from analysis.cli import main

if __name__ == "__main__":
    sys.exit(main(["wiki-check", *sys.argv[1:]]))
