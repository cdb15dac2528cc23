"""What ``run``, ``report``, ``adjudicate`` and ``nightly`` write for browsers and CI systems:
the check-in's page, the experiment's history index, ``--junit`` and ``--summary``.

Each writer is a stage of :mod:`analysis.publish`; here they are only wired to what the
command knows (the report it compiled, the wiki pages it placed, the history it appended).
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from analysis.contract.folder import load_checkin
from analysis.contract.layout import history_figures_dir, output_root_of
from analysis.contract.records import Verdict
from analysis.errors import CheckinError
from analysis.history.night import night_trend
from analysis.history.series import nights
from analysis.history.store import open_store
from analysis.publish.history_index import INDEX, write_history_index
from analysis.publish.junit import write_junit
from analysis.publish.page import Links, default_links, write_page
from analysis.publish.summary import write_summary
from analysis.report.placer import pages_placed_from


def page(checkin_dir: Path, *, report_pdf: Path | None = None, wiki: Path | None = None,
         wiki_pages: Sequence[Path] | None = None, history_index: Path | None = None,
         project: Path | None = None) -> Path:
    """Write the check-in's ``index.html``, its trend figure as of its night drawn first when
    it is in a history (:func:`analysis.history.night.night_trend`): linked to its PDF (default: where the layout puts it,
    when compiled), the wiki pages holding its evidence (default: found in ``wiki``) and the
    experiment's history index (default: when it exists); its provenance names ``project``'s
    git commit (default: the check-in's recorded one)."""
    problem = None
    try:  # the trend as of the check-in's night (drawn once; an old check-in folder gets it here)
        night_trend(checkin_dir, project=project)
    except CheckinError as err:
        problem = str(err)
    base = default_links(load_checkin(checkin_dir, verify_figures=False))
    pages = tuple(wiki_pages) if wiki_pages is not None else tuple(pages_placed_from(checkin_dir, wiki) if wiki else ())
    return write_page(checkin_dir, links=Links(report_pdf=report_pdf or base.report_pdf, wiki_pages=pages,
                                               history_index=history_index or base.history_index,
                                               trend_png=base.trend_png, trend_through=base.trend_through,
                                               trend_problem=problem), project=project)


def history_index_path(checkin_dir: Path) -> Path | None:
    """Where the history index of the check-in's experiment goes (None: not in the dated layout)."""
    root = output_root_of(checkin_dir)
    if root is None:
        return None
    return history_figures_dir(root, load_checkin(checkin_dir, verify_figures=False).experiment) / INDEX


def history_index(checkin_dir: Path, *, project: Path | None = None) -> Path | None:
    """Rewrite the history index of the check-in's experiment (None: not in the dated layout),
    naming ``project``'s git commit (default: the newest night's recorded one)."""
    root = output_root_of(checkin_dir)
    if root is None:
        return None
    experiment = load_checkin(checkin_dir, verify_figures=False).experiment
    with open_store(root) as (store, _):
        folders = [root / n.key for n in nights(store, experiment)]
    return write_history_index(root, experiment, folders, project=project)


def ci_outputs(args: argparse.Namespace, checkin_dir: Path, verdicts: Sequence[Verdict]) -> list[Path]:
    """The files ``--junit`` and ``--summary`` ask for."""
    written = []
    if args.junit or args.summary:
        checkin = load_checkin(checkin_dir, verify_figures=False)
        if args.junit:
            written.append(write_junit(Path(args.junit), checkin, verdicts))
        if args.summary:
            written.append(write_summary(Path(args.summary), checkin, verdicts, page_link=args.page_url))
    return written
