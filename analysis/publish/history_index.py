"""An experiment's history index: ``<root>/history/<experiment>/index.html``, one row per night.

Each row is the check-in that stands for a night (the history's choice, handed in by the
caller: :func:`analysis.history.series.nights`), read from its folder through the contract:
its verdicts, the steps its night brought (``history.json``), its problems, and links to its
page and its PDF. The newest night comes first; the trend figure of the experiment is
embedded when it is drawn. No script: the page is a table.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from markupsafe import Markup

from analysis.contract.folder import load_checkin
from analysis.contract.history import load_history
from analysis.contract.layout import history_figures_dir
from analysis.contract.records import ContractError
from analysis.fsutil import atomic_write_text
from analysis.provenance import git_commit, stamp
from analysis.publish import html
from analysis.publish.numbers import change, num
from analysis.publish.page import PAGE

#: The index's file name in an experiment's history folder.
INDEX = "index.html"


@dataclass(frozen=True)
class NightRow:
    """One night as the index shows it."""

    night: str
    checkin_id: str
    verdicts: tuple[tuple[str, str], ...]     # (claim, verdict)
    steps: tuple[dict[str, str], ...]
    problems: tuple[str, ...]
    page: str | None                          # link to the night's page, relative to the index
    pdf: str | None
    unreadable: str | None = None             # why the folder could not be read
    commit: str = "unknown"                   # the git commit the check-in recorded


def _rel(target: Path, base: Path) -> str:
    return "/".join(Path(os.path.relpath(target.absolute(), base.absolute())).parts)


def night_row(folder: Path, index_dir: Path) -> NightRow:
    """The row of the check-in ``folder`` (a folder that cannot be read is a row saying why)."""
    try:
        checkin = load_checkin(folder, verify_figures=False)
        note = load_history(folder)
    except ContractError as err:
        return NightRow("?", folder.name, (), (), (), None, None, unreadable=str(err))
    steps = tuple({"kind": s.kind, "text": f"{s.metric} of {s.variant} {num(s.before)} -> {num(s.after)} "
                                            f"({change(s.after, s.before)})"}
                  for s in (note.steps if note is not None else ()))
    page = folder / PAGE
    pdf = checkin.report_dir / "report.pdf"
    return NightRow(night=checkin.manifest.date, checkin_id=checkin.checkin_id,
                    verdicts=tuple((v.claim_id, v.verdict) for v in (checkin.verdicts or ())), steps=steps,
                    problems=checkin.manifest.problems, page=_rel(page, index_dir) if page.is_file() else None,
                    pdf=_rel(pdf, index_dir) if pdf.is_file() else None, commit=checkin.manifest.git_commit)


def write_history_index(root: Path, experiment: str, nights: Sequence[Path], *, project: Path | None = None) -> Path:
    """Write the experiment's history index from the check-in folders of its nights (oldest
    first, as the history lists them) and return its path. Its provenance names ``project``'s
    git commit (default: the one the newest night recorded).

    Raises:
        CheckinError: the index cannot be rendered or written.
    """
    out_dir = history_figures_dir(root, experiment)
    rows = [night_row(Path(f), out_dir) for f in reversed(list(nights))]
    recorded = [r.commit for r in rows if r.unreadable is None]  # the newest first
    commit = git_commit(project) if project is not None or not recorded else recorded[0]
    trend = out_dir / "trends.png"
    context: dict[str, Any] = {
        "experiment": experiment, "rows": [r.__dict__ for r in rows], "nights": len(rows),
        "trend": html.png_data_url(trend) if trend.is_file() else None, "stamp": stamp(commit),
    }
    css = html.asset(html.PAGE_CSS)
    text = html.render("history.html.j2", page=context, css=Markup(css), csp=html.csp([], [css]))
    return atomic_write_text(out_dir / INDEX, text)
