"""Writing a check-in folder so that nothing already written is lost.

The folder is built beside its final place (a hidden staging folder), every file written
atomically, then swapped in whole (:func:`analysis.fsutil.replace_dir`): readers see the old
folder or the new one, never a mix. In the dated layout the day's lock is held from choosing
the folder's name to the swap, so two check-ins of one minute get two folders
(``checkin_PM0130``, ``checkin_PM0130-2``); a lock on the final folder itself keeps two
check-ins into one ``--out`` from interleaving. Staging folders a killed check-in left are
removed under those locks.
"""
from __future__ import annotations

import contextlib
import glob as globmod
import io
import json
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import orjson

from analysis.contract.folder import distributions_document, flat_row, metrics_document, runs_document
from analysis.contract.layout import CHECKIN_ID_RE, CHECKIN_LOCK, CheckinPaths, day_dir, new_checkin_dir, run_dir
from analysis.contract.records import DistributionRecord, Json, Manifest, MetricRecord, RunRecord
from analysis.errors import CheckinError
from analysis.fsutil import (
    DIR_MODE,
    OutputError,
    atomic_write_bytes,
    atomic_write_text,
    confined,
    file_lock,
    replace_dir,
    try_lock,
)


class OutputsError(CheckinError):
    """The check-in folder cannot be written where it was asked for."""


@dataclass(frozen=True)
class Destination:
    """Where a check-in goes: its final folder and id, and whether it is in the dated layout."""

    folder: Path
    checkin_id: str
    dated: bool
    day_dir: Path | None


@contextlib.contextmanager
def destination(root: Path, experiment: str, when: datetime, out: Path | None) -> Iterator[Destination]:
    """Choose the check-in's folder and hold the locks that make it ours until the swap.

    ``out`` given: that folder (replaced whole if it exists). Else the first free
    ``<root>/logs_<day>/<experiment>/run/checkin_<slot>[-n]``, which must stay inside ``root``
    (symlinks below it included).
    """
    with contextlib.ExitStack() as stack:
        if out is not None:
            final, dated, day = out, False, None
        else:
            day = day_dir(root, when)
            run = run_dir(root, when, experiment)
            confined(root, run / "checkin_", "check-in folder")  # before the lock writes into the day folder
            stack.enter_context(file_lock(day / CHECKIN_LOCK))
            final = new_checkin_dir(run, when)
            confined(root, final, "check-in folder")
            dated = True
        stack.enter_context(file_lock(final.parent / f".{final.name}.lock"))
        _clear_stale(final)
        if dated:
            _clear_abandoned(final.parent, final)
        checkin_id = final.name if dated else _undated_id(when)
        yield Destination(final, checkin_id, dated, day)


def _undated_id(when: datetime) -> str:
    return f"checkin_{when.strftime('%p%I%M')}"


def _clear_stale(final: Path) -> None:
    """Remove staging and swapped-out folders a killed check-in left beside ``final``.

    Only called under ``final``'s lock, so no live check-in is writing any of them.
    """
    for p in final.parent.glob(f".{globmod.escape(final.name)}.*"):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)


def _clear_abandoned(run: Path, final: Path) -> None:
    """Remove the staging and swapped-out folders that check-ins of other minutes, killed, left
    in the dated run folder ``run`` (the tool's own): each only while its check-in's lock is
    ours, so a live check-in of another minute keeps its staging folder."""
    for p in run.glob(".checkin_*.*"):
        name = p.name[1:].split(".", 1)[0]
        if name == final.name or not CHECKIN_ID_RE.match(name) or not p.is_dir() or p.is_symlink():
            continue
        with try_lock(run / f".{name}.lock") as ours:
            if ours:
                shutil.rmtree(p, ignore_errors=True)


@contextlib.contextmanager
def staged(final: Path) -> Iterator[CheckinPaths]:
    """A staging folder beside ``final``, swapped in when the block ends without error and
    removed otherwise (an OutputError then names ``final``, not the staging folder)."""
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
        staging.chmod(DIR_MODE)
    except OSError as err:
        raise OutputsError(f"{final.parent}: cannot write the check-in here: {err.strerror or err}") from err
    try:
        yield CheckinPaths(staging)
        replace_dir(staging, final)
    except OutputError as err:
        shutil.rmtree(staging, ignore_errors=True)
        raise OutputError(f"{final}: check-in not written, the previous one (if any) is kept: {err}") from err
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


#: numpy scalars (a reducer's float64) written as the numbers they are, as json wrote them
_NUMPY = orjson.OPT_SERIALIZE_NUMPY


def _one_per_line(doc: Mapping[str, Json], key: str) -> str:
    """``doc`` as JSON with each item of its list ``key`` on a line of its own: as readable as an
    indented file and written by orjson (an indented dump of json's is pure Python: ten times
    slower at a campaign's 5,000 records)."""
    head = orjson.dumps({k: v for k, v in doc.items() if k != key}, option=_NUMPY).decode()[:-1]
    items = doc[key]
    assert isinstance(items, list)
    body = ",\n".join(orjson.dumps(x, option=_NUMPY).decode() for x in items)
    return f'{head}{", " if len(doc) > 1 else ""}"{key}": [\n{body}\n]}}\n'


def write_tables(paths: CheckinPaths, records: Sequence[MetricRecord], regime_keys: Sequence[str]) -> None:
    """metrics.json, and the same records flat as metrics.csv and metrics.parquet."""
    import pandas as pd

    atomic_write_text(paths.metrics_json, _one_per_line(metrics_document(records, regime_keys), "records"))
    columns = list(flat_row(records[0], regime_keys)) if records else []
    df = pd.DataFrame.from_records([flat_row(r, regime_keys) for r in records], columns=columns or None)
    atomic_write_text(paths.metrics_csv, df.to_csv(index=False))
    buf = io.BytesIO()
    if records:
        df = df.astype({"seed": "string", "value": "float64", **{k: "string" for k in regime_keys}})
    df.to_parquet(buf, index=False)
    atomic_write_bytes(paths.metrics_parquet, buf.getvalue())


def write_runs(paths: CheckinPaths, runs: Sequence[RunRecord]) -> None:
    atomic_write_text(paths.runs_json, _one_per_line(runs_document(runs), "runs"))


def write_distributions(paths: CheckinPaths, records: Sequence[DistributionRecord]) -> None:
    atomic_write_bytes(paths.distributions_json, orjson.dumps(distributions_document(records), option=_NUMPY))


def write_manifest(paths: CheckinPaths, manifest: Manifest) -> None:
    atomic_write_text(paths.manifest, json.dumps(manifest.to_dict(), indent=1))
