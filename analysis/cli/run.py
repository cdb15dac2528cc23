"""``checkin run [TEMPLATE]``: the check-in (metrics, figures, manifest) of one mission's logs."""
from __future__ import annotations

import argparse
import functools
import sys

from analysis.checkin.orchestrator import CheckinResult, run_checkin
from analysis.checkin.orchestrator.summary import summary_table
from analysis.cli import EXIT_INCOMPLETE, EXIT_OK, outputs
from analysis.cli.demo import ensure_logs
from analysis.project import find_project
from analysis.resources import DEMO_TEMPLATE
from analysis.schema.template import load_template


def report_problems(command: str, result: CheckinResult, allow_partial: bool) -> int:
    """Say each run that did not go well (once), and what the check-in's problems make of the
    exit code: :data:`EXIT_INCOMPLETE` for a partial check-in unless it was let through."""
    for r in result.runs:
        if r.status not in ("ok", "failed"):  # a failed run is one of the problems, said below
            print(f"  run {r.run} ({r.variant}): {r.status}: {'; '.join(r.reasons)}", file=sys.stderr)
    problems = result.manifest.problems
    if not problems:
        return EXIT_OK
    for line in problems:
        print(f"checkin {command}: {line}", file=sys.stderr)
    if allow_partial:
        print(f"checkin {command}: partial check-in let through (--allow-partial): {len(problems)} problem(s)",
              file=sys.stderr)
        return EXIT_OK
    print(f"checkin {command}: the check-in is partial ({len(problems)} problem(s)); it is written and marked so; "
          "--allow-partial accepts it", file=sys.stderr)
    return EXIT_INCOMPLETE


def main(args: argparse.Namespace) -> int:
    template_path = args.template or DEMO_TEMPLATE
    template = load_template(template_path)
    project = find_project(args.project, template=template.path)
    ensure_logs(template, args.logs, project)
    # the page is written into the staging folder: it is swapped in with the check-in, or neither is
    page = None if args.no_html else functools.partial(outputs.page, wiki=project.wiki, project=project.root)
    result = run_checkin(
        template_path, logs=args.logs, out=args.out, jobs=args.jobs, scheduler=args.scheduler,
        cache_dir=False if args.no_cache else args.cache, date=args.date, allow_partial=args.allow_partial,
        project=project, finish=page,
    )
    m = result.manifest
    print(summary_table(result.runs, result.records, m.summary_metrics, m.incumbent))
    print(f"check-in written to {result.checkin_dir}" + ("" if args.no_html else " (its page: index.html)"))
    return report_problems("run", result, args.allow_partial)
