"""``checkin init LOG... [--out FILE]``: a starter check-in template written from the logs (a
folder stands for the MCAP files in it)."""
from __future__ import annotations

import argparse
from pathlib import Path

from analysis.checkin.starter import StarterError, write_starter
from analysis.cli.logpaths import log_paths


def main(args: argparse.Namespace) -> int:
    paths, problems = log_paths(args.logs)
    if not paths:
        raise StarterError(problems[0] if problems else "no log given")
    out = write_starter(paths, Path(args.out), force=args.force, experiment=args.experiment)
    left = f"; {out.left_out} topic(s) left out, listed in it" if out.left_out else ""
    print(f"wrote {out.path}: a starter template from {out.logs} log(s) with {out.signals} active signal(s){left}; "
          f"it loads and runs as written: try `checkin run {out.path}` and edit it (docs/your_robot.md); "
          f"its paths are relative to the project folder {out.root}")
    return 0
