#!/usr/bin/env python3
"""Place a check-in's figures, numbers and verdicts in the wiki (same as `checkin place`).

Usage: validation/place_wiki_evidence.py CHECKIN_DIR [--wiki DIR]
The work is done by analysis.report.placer.place; this entry only wires the command line.
"""
from __future__ import annotations

import sys

from analysis.cli import main

if __name__ == "__main__":
    sys.exit(main(["place", *sys.argv[1:]]))
