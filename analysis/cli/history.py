"""``checkin history``: each metric per night, trend figures, the steps; ``--rebuild`` the store.

The output root is the template's (``outputs.root`` in its project), or ``--root DIR``; the
experiment is ``--experiment``, else the template's, else the only one in the history.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from analysis.cli import EXIT_OK
from analysis.contract.layout import history_db
from analysis.history import series, trends
from analysis.history.store import HistoryError, SyncResult, open_store, rebuild
from analysis.project import find_project, project_of
from analysis.resources import DEMO_TEMPLATE
from analysis.schema.template import load_template


def _root_and_experiment(args: argparse.Namespace) -> tuple[Path, str | None, Path]:
    """The output root, the template's experiment and the project (whose git commit the trend
    figures' provenance names: the one holding the root, with --root alone)."""
    if args.root and not args.template:
        return Path(args.root), None, (find_project(args.project) if args.project else project_of(args.root)).root
    template = load_template(args.template or DEMO_TEMPLATE)
    project = find_project(args.project, template=template.path)
    root = Path(args.root) if args.root else project.resolve(template.output_root)
    return root, template.experiment, project.root


def _say_sync(synced: SyncResult) -> None:
    for key, why in synced.skipped:
        print(f"checkin history: skipped {key}: {why}", file=sys.stderr)


def main(args: argparse.Namespace) -> int:
    root, default_experiment, project = _root_and_experiment(args)
    if args.rebuild:
        result = rebuild(root)
        _say_sync(result)
        print(f"rebuilt {history_db(root)}: {len(result.added)} check-in(s), {len(result.skipped)} skipped")
        return EXIT_OK
    with open_store(root) as (store, synced):
        _say_sync(synced)
        have = series.experiments(store)
        experiment = args.experiment or default_experiment
        if not args.experiment and experiment not in have and len(have) == 1:
            experiment = have[0]
        if experiment is None:
            raise HistoryError(f"{store.path}: name an experiment (--experiment); experiments: {', '.join(have) or 'none'}")
        rep = trends.report(store, experiment, metrics=args.metric, variants=args.variant, since=args.since,
                            project=project)
        if not args.no_figures:  # under the history's lock, like the nightly's drawing of them
            rep.figures.update(trends.write_figures(rep, root))
    if args.json:
        print(json.dumps(trends.as_json(rep), indent=1, sort_keys=True))
    else:
        print(trends.format_tables(rep))
        for kind, path in rep.figures.items():
            print(f"{kind}: {path}")
    return EXIT_OK
