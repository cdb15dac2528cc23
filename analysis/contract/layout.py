"""The output layout: the one place that knows folder and file names.

Under an output root (the template's ``outputs.root``, inside the project)::

    <root>/
      history.duckdb  .history.lock                    the history store (every check-in below, :mod:`analysis.history`)
      history/<experiment>/trends.png|.pdf|.json       the trend figures of ``checkin history``
      logs_<Mon><DD>_<YY>/                             one folder per night (the "day folder")
        CLAIMS.md  claims.jsonl  .claims.lock          the day ledgers
        .checkin.lock
        <experiment>/run/
          checkin_<AM|PM><HHMM>[-<n>]/                 one check-in (:class:`CheckinPaths`; its trend/: the trend as of its night)
          reports/run_<AM|PM><HHMM>[-<n>]/             its report (report.tex, report.pdf)

The caches sit in the project's ``.checkin/cache/`` (``ingest/``, ``results/``, ``figures/``;
:mod:`analysis.project`). A check-in written elsewhere (``checkin run --out DIR``) keeps the same files; its ledgers go
in DIR's parent folder and its report in ``DIR/../reports/``. Where a check-in's ledgers and
report are follow from where its folder is (:func:`ledger_dir`), so a check-in moved or
copied elsewhere is judged in its new place, never in a ledger it left behind.
"""
from __future__ import annotations

import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import date, datetime
from pathlib import Path

#: ``checkin_PM0130`` or, for a second check-in in the same minute, ``checkin_PM0130-2``.
CHECKIN_ID_RE = re.compile(r"^checkin_(?P<slot>(?:AM|PM)\d{4}(?:-[0-9]{1,4})?)$")
DAY_RE = re.compile(r"^logs_[A-Z][a-z]{2}\d{2}_\d{2}$")
#: Most check-ins in one minute of one experiment (each gets its own folder).
MAX_PER_MINUTE = 9999

LEDGER_MD = "CLAIMS.md"
LEDGER_JSONL = "claims.jsonl"
CLAIMS_LOCK = ".claims.lock"
CHECKIN_LOCK = ".checkin.lock"
REPORT_LOCK = ".report.lock"
#: The history store under the output root (a DuckDB file; DuckDB keeps its journal beside it
#: as ``<name>.wal``) and the lock every reader and writer of it holds.
HISTORY_DB = "history.duckdb"
HISTORY_LOCK = ".history.lock"
HISTORY_DIR = "history"


#: The nights a check-in may belong to. Day folders name a night with a two-digit year
#: (``logs_Dec14_26``), which is one night only within one century: a date outside this range
#: (``--date 2126-12-01`` would land in 2026-12-01's folder and ledgers) is refused.
FIRST_NIGHT = date(2000, 1, 1)
LAST_NIGHT = date(2099, 12, 31)
_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


def night_in_range(day: date) -> bool:
    """``day`` is a night the day folders can name (:data:`FIRST_NIGHT` .. :data:`LAST_NIGHT`)."""
    return FIRST_NIGHT <= (day.date() if isinstance(day, datetime) else day) <= LAST_NIGHT


def day_folder_name(when: datetime) -> str:
    """``logs_Dec14_26`` for 14 December 2026 (English month names whatever the locale).

    Raises:
        ValueError: ``when`` is outside :data:`FIRST_NIGHT` .. :data:`LAST_NIGHT`.
    """
    if not night_in_range(when):
        raise ValueError(f"{when.date()} is outside {FIRST_NIGHT}..{LAST_NIGHT}, the nights a day folder can name")
    return f"logs_{_MONTHS[when.month - 1]}{when.day:02d}_{when.year % 100:02d}"


def clock_slot(when: datetime) -> str:
    """``PM0130`` for 13:30."""
    return when.strftime("%p%I%M")


def day_dir(root: Path, when: datetime) -> Path:
    return Path(root) / day_folder_name(when)


def run_dir(root: Path, when: datetime, experiment: str) -> Path:
    """``<root>/logs_<day>/<experiment>/run``: where the night's check-ins of one experiment go."""
    return day_dir(root, when) / experiment / "run"


def new_checkin_dir(run: Path, when: datetime) -> Path:
    """The first free check-in folder of ``when``'s minute under ``run``: ``checkin_<slot>``,
    then ``checkin_<slot>-2``, ... Call it under the day's lock, so two check-ins of one minute
    never pick the same folder. Left-over staging folders do not count as taken."""
    base = f"checkin_{clock_slot(when)}"
    for n in range(1, MAX_PER_MINUTE + 1):
        name = base if n == 1 else f"{base}-{n}"
        if not (run / name).exists():
            return run / name
    raise FileExistsError(f"{run}: {MAX_PER_MINUTE} check-ins in the minute {base}; none is free")


def slot_of(checkin_id: str) -> str | None:
    """``PM0130`` (or ``PM0130-2``) of a check-in id, None when the id is not of that form."""
    m = CHECKIN_ID_RE.match(checkin_id)
    return m.group("slot") if m else None


def report_dir(checkin_folder: Path, checkin_id: str) -> Path:
    """``<run>/reports/run_<slot>`` beside the check-in ``<run>/checkin_<slot>``."""
    slot = slot_of(checkin_id) or checkin_folder.name
    return checkin_folder.parent / "reports" / f"run_{slot}"


@dataclass(frozen=True)
class CheckinPaths:
    """The files of one check-in folder."""

    folder: Path

    @property
    def manifest(self) -> Path:
        return self.folder / "manifest.json"

    @property
    def metrics_json(self) -> Path:
        return self.folder / "metrics.json"

    @property
    def metrics_csv(self) -> Path:
        return self.folder / "metrics.csv"

    @property
    def metrics_parquet(self) -> Path:
        return self.folder / "metrics.parquet"

    @property
    def runs_json(self) -> Path:
        return self.folder / "runs.json"

    @property
    def distributions_json(self) -> Path:
        return self.folder / "distributions.json"

    @property
    def verdicts_json(self) -> Path:
        return self.folder / "verdicts.json"

    @property
    def template_copy(self) -> Path:
        return self.folder / "template.yaml"

    @property
    def claims_copy(self) -> Path:
        return self.folder / "claims.yaml"

    @property
    def history_json(self) -> Path:
        """This night in the history (steps, since last night), written after the history append."""
        return self.folder / "history.json"

    @property
    def trend_dir(self) -> Path:
        """The experiment's trend figure as of this night (its nights up to and including this
        one, this check-in standing for it): ``trends.png|.pdf|.json``, drawn for the page."""
        return self.folder / "trend"

    @property
    def figures_dir(self) -> Path:
        return self.folder / "figures"

    def figure_file(self, name: str, ext: str) -> str:
        """A figure's path relative to the check-in folder, as the manifest records it."""
        return f"figures/{name}.{ext}"



def in_dated_layout(folder: Path) -> bool:
    """``folder`` is ``<root>/logs_<day>/<experiment>/run/<name>``."""
    parents = Path(folder).absolute().parents
    return len(parents) >= 3 and parents[0].name == "run" and bool(DAY_RE.match(parents[2].name))


def ledger_dir(folder: Path) -> Path:
    """The folder of the ledgers (CLAIMS.md, claims.jsonl) that judge the check-in ``folder``:
    its day folder when it sits in the dated layout (however it was named), else its parent."""
    folder = Path(os.path.normpath(Path(folder).absolute()))
    return folder.parents[2] if in_dated_layout(folder) else folder.parent


def history_db(root: Path) -> Path:
    """The history store of an output root: ``<root>/history.duckdb``."""
    return Path(root) / HISTORY_DB


def history_lock(root: Path) -> Path:
    return Path(root) / HISTORY_LOCK


def history_figures_dir(root: Path, experiment: str) -> Path:
    """Where ``checkin history`` writes an experiment's trend figures: ``<root>/history/<experiment>``."""
    return Path(root) / HISTORY_DIR / experiment


def output_root_of(folder: Path) -> Path | None:
    """The output root holding the check-in ``folder`` in the dated layout, None outside it."""
    folder = Path(os.path.normpath(Path(folder).absolute()))
    return folder.parents[3] if in_dated_layout(folder) else None


#: Inside a cache folder (the project's ``.checkin/cache``, or ``--cache DIR``):
def results_cache(cache: Path) -> Path:
    return cache / "results"


def figures_cache(cache: Path) -> Path:
    return cache / "figures"


def ingest_cache(cache: Path) -> Path:
    return cache / "ingest"


def sibling_checkins(folder: Path) -> Iterator[Path]:
    """Every check-in folder of the same experiment under the same output root as ``folder``
    (a check-in in the dated layout), any night. Nothing for a folder outside the layout."""
    folder = folder.resolve()
    if not in_dated_layout(folder):
        return
    parents = folder.parents
    experiment = parents[1].name
    for manifest in sorted(parents[3].glob(f"logs_*/{experiment}/run/checkin_*/manifest.json")):
        yield manifest.parent


def checkins_under(root: Path) -> Iterator[Path]:
    """Every check-in folder in the dated layout under an output root, in name order."""
    for manifest in sorted(Path(root).glob("logs_*/*/run/checkin_*/manifest.json")):
        if DAY_RE.match(manifest.parents[3].name):
            yield manifest.parent
