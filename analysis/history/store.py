"""The history store: every check-in under an output root in one DuckDB database.

``<root>/history.duckdb`` (:func:`analysis.contract.layout.history_db`) mirrors the check-in
folders in the dated layout under the root (``logs_<day>/<experiment>/run/checkin_*``), which
stay the source of truth: :func:`sync` brings the database level with them (adds the folders
it lacks, drops those gone from disk, reloads those whose files changed), in one transaction.
A kill at any instant therefore leaves the database as it was before that transaction or
after it (DuckDB's write-ahead log), and the next sync catches up: after it the database
equals a :func:`rebuild`, which writes a new database from the folders into a temp file and
renames it in.

Every reader and writer holds ``<root>/.history.lock`` (:func:`analysis.fsutil.file_lock`,
the ledgers' discipline), so the nightly's append and ``checkin history`` never meet inside
DuckDB. A database that cannot be opened (not a DuckDB file, written by another DuckDB
storage version, a schema this code does not know) is one :class:`HistoryError` naming the
file and the way out (``checkin history --rebuild``); nothing is deleted or recreated behind
the user's back.

Tables (a check-in is ``checkin_key``: its folder relative to the root):

- ``checkins``: one row per check-in (id, experiment, night, times, template path and sha256,
  tool version and git commit, partial, incumbent, summary metrics, regime keys, the metrics'
  better directions from its claims, the manifest's sha256, the files' fingerprint);
- ``runs``: one row per run (variant, seed, regime, the sha256 of its parameters, the code
  commit from its metadata, status, the log's sha256);
- ``params``: the runs' parameters (JSON), once per distinct set;
- ``metrics``: one row per metric record (run, variant, seed, regime, metric, value (NULL when
  not usable), unit, status, n, and why it is left out of its variant's headline value, NULL when
  it is not: :func:`analysis.contract.headline.excluded_why`);
- ``verdicts``: one row per claim verdict (adjudication id, time, claim, verdict, candidate,
  incumbent, regime, reasons);
- ``skipped``: folders that could not be read (and why), so they are not retried until they change;
- ``meta``: the store's schema version.

The view ``metric_records`` joins them into the flat record the issue asks for (night,
check-in id, experiment, template hash, code commit and parameters of the run, variant, seed,
regime, metric, value, unit).
"""
from __future__ import annotations

import contextlib
import glob
import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import TYPE_CHECKING, Any

from analysis.contract.folder import load_checkin
from analysis.contract.layout import checkins_under, history_db, history_figures_dir, history_lock
from analysis.errors import CheckinError
from analysis.fsutil import OutputError, clear_stale_temps, confined, file_lock
from analysis.history.rows import CheckinRows, checkin_rows, folder_key

if TYPE_CHECKING:
    import duckdb

#: Bump when the tables change: an older database is refused with the hint to rebuild it.
STORE_VERSION = "2"

TABLES: dict[str, str] = {
    "meta": "key VARCHAR, value VARCHAR",
    "checkins": ("checkin_key VARCHAR NOT NULL, checkin_id VARCHAR NOT NULL, experiment VARCHAR NOT NULL, "
                 "night DATE NOT NULL, started VARCHAR, finished VARCHAR, template_path VARCHAR, template_sha256 VARCHAR, "
                 "tool_version VARCHAR, git_commit VARCHAR, partial BOOLEAN, incumbent VARCHAR, summary_metrics VARCHAR, "
                 "regime_keys VARCHAR, better VARCHAR, manifest_sha256 VARCHAR, fingerprint VARCHAR"),
    "runs": ("checkin_key VARCHAR NOT NULL, run VARCHAR, variant VARCHAR, seed VARCHAR, regime VARCHAR, "
             "params_sha256 VARCHAR, code_commit VARCHAR, status VARCHAR, log_sha256 VARCHAR"),
    "params": "params_sha256 VARCHAR NOT NULL, params VARCHAR",
    "metrics": ("checkin_key VARCHAR NOT NULL, run VARCHAR, variant VARCHAR, seed VARCHAR, regime VARCHAR, "
                "metric VARCHAR, value DOUBLE, unit VARCHAR, status VARCHAR, n BIGINT, excluded VARCHAR"),
    "verdicts": ("checkin_key VARCHAR NOT NULL, adjudication_id VARCHAR, time VARCHAR, claim_id VARCHAR, verdict VARCHAR, "
                 "candidate VARCHAR, incumbent VARCHAR, regime VARCHAR, reasons VARCHAR"),
    "skipped": "checkin_key VARCHAR NOT NULL, fingerprint VARCHAR, reason VARCHAR",
}
#: the tables that hold one check-in's rows (keyed by ``checkin_key``)
PER_CHECKIN = ("checkins", "runs", "metrics", "verdicts", "skipped")
VIEW = """CREATE VIEW metric_records AS
SELECT c.night, c.checkin_id, c.experiment, c.template_sha256, c.git_commit AS tool_commit, r.code_commit,
       p.params, m.run, m.variant, m.seed, m.regime, m.metric, m.value, m.unit, m.status, m.excluded, m.checkin_key
FROM metrics m JOIN checkins c USING (checkin_key)
LEFT JOIN runs r ON r.checkin_key = m.checkin_key AND r.run = m.run
LEFT JOIN params p ON p.params_sha256 = r.params_sha256"""
#: the files of a check-in folder whose change means its rows must be reloaded
FINGERPRINTED = ("manifest.json", "metrics.json", "runs.json", "verdicts.json")
REBUILD_HINT = "run `checkin history --rebuild` to rebuild it from the check-in folders"


class HistoryError(CheckinError):
    """The history store cannot be opened, read or written."""


def _duckdb() -> Any:
    import duckdb

    return duckdb


def _why(err: Exception) -> str:
    return (str(err).strip().splitlines() or [type(err).__name__])[0][:300]


def fingerprint(folder: Path) -> str:
    """The quick key of the files a check-in's rows come from: size, modification and change
    times and inode of each. When it is the one stored, the folder is taken as unchanged
    without reading it (a file's ctime moves on every write, even one that puts its size and
    mtime back); when it is not, :func:`content_sha256` decides (see :func:`_changed`)."""
    parts = []
    for name in FINGERPRINTED:
        try:
            st = (folder / name).stat()
            parts.append(f"{st.st_size}:{st.st_mtime_ns}:{st.st_ctime_ns}:{st.st_ino}")
        except OSError:
            parts.append("-")
    return "|".join(parts)


def content_sha256(folder: Path) -> str:
    """The sha256 of the bytes of the files a check-in's rows come from (each named, a missing
    one marked), so an edit is found whatever the file's size and times say."""
    h = hashlib.sha256()
    for name in FINGERPRINTED:
        h.update(name.encode() + b"\0")
        try:
            data = (folder / name).read_bytes()
        except OSError:
            h.update(b"-\0")
            continue
        h.update(f"{len(data)}\0".encode() + data)
    return h.hexdigest()


def _changed(stored: str | None, folder: Path, quick: str) -> str | None:
    """None when the quick key is the one ``stored`` (the folder is unchanged), else the
    fingerprint to store now: ``<quick key>#<content sha256>`` (:func:`_sync` reloads the
    folder's rows only when the content sha256 differs from the stored one)."""
    if stored is not None and stored.partition("#")[0] == quick:
        return None
    return f"{quick}#{content_sha256(folder)}"


@dataclass
class SyncResult:
    """What a sync changed: check-in keys added (or reloaded), removed, skipped (key, why)."""

    added: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    checkins: int = 0


class Store:
    """An open history database; use :func:`open_store` (it holds the lock)."""

    def __init__(self, root: Path, con: duckdb.DuckDBPyConnection) -> None:
        self.root = Path(root)
        self.con = con

    @property
    def path(self) -> Path:
        return history_db(self.root)

    def query(self, sql: str, params: list[Any] | None = None) -> list[tuple[Any, ...]]:
        """Rows of ``sql``; a DuckDB error is a :class:`HistoryError` naming the database."""
        try:
            return self.con.execute(sql, params or []).fetchall()
        except _duckdb().Error as err:
            raise HistoryError(f"{self.path}: cannot read the history ({_why(err)}); {REBUILD_HINT}") from err

    def columns(self, sql: str, params: list[Any] | None = None) -> dict[str, Any]:
        """``sql``'s result as numpy columns."""
        try:
            return dict(self.con.execute(sql, params or []).fetchnumpy())
        except _duckdb().Error as err:
            raise HistoryError(f"{self.path}: cannot read the history ({_why(err)}); {REBUILD_HINT}") from err

    def sync(self) -> SyncResult:
        """Bring the database level with the check-in folders under the root (one transaction)."""
        return _sync(self)


def _create(con: duckdb.DuckDBPyConnection) -> None:
    for name, columns in TABLES.items():
        con.execute(f"CREATE TABLE {name} ({columns})")
    con.execute(VIEW)
    con.execute("INSERT INTO meta VALUES ('store_version', ?)", [STORE_VERSION])


def _connect(path: Path, *, create: bool) -> duckdb.DuckDBPyConnection:
    """Open (or, when ``create``, start) the database at ``path``, its schema checked.

    Raises:
        HistoryError: not a DuckDB database, another storage version, another schema.
    """
    duckdb = _duckdb()
    fresh = not path.exists()
    if fresh and not create:
        raise HistoryError(f"{path}: no history database here; {REBUILD_HINT}")
    try:
        con = duckdb.connect(str(path))
    except duckdb.Error as err:
        raise HistoryError(f"{path}: cannot open the history database ({_why(err)}); {REBUILD_HINT}") from None
    try:
        tables = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
        if fresh or not tables:
            _create(con)
            return con
        missing = sorted(set(TABLES) - tables)
        if missing:
            raise HistoryError(f"{path}: not a history database of this tool (no table {', '.join(missing)}); {REBUILD_HINT}")
        version = con.execute("SELECT value FROM meta WHERE key = 'store_version'").fetchall()
        if version != [(STORE_VERSION,)]:
            found = version[0][0] if version else "none"
            raise HistoryError(f"{path}: history store version {found}, this tool writes version {STORE_VERSION}; "
                               f"{REBUILD_HINT}")
    except duckdb.Error as err:
        con.close()
        raise HistoryError(f"{path}: cannot read the history database ({_why(err)}); {REBUILD_HINT}") from None
    except HistoryError:
        con.close()
        raise
    return con


def confine(root: Path, experiment: str | None = None) -> None:
    """The history's paths under ``root`` stay inside it, like every other output: the database,
    its journal and lock, and (given an experiment) its trend figures' folder. A symlink there
    that leaves the root (even a dangling one, which DuckDB would create a database through) is
    refused before anything is written.

    Raises:
        OutputError: one of them resolves outside the root.
    """
    db = history_db(root)
    for path, what in ((db, "history database"), (Path(f"{db}.wal"), "history journal"),
                       (history_lock(root), "history lock")):
        confined(root, path, what)
    if experiment is not None:
        confined(root, history_figures_dir(root, experiment), "history figures folder")


@contextlib.contextmanager
def open_store(root: Path, *, sync: bool = True, create: bool = True,
               timeout_s: float = 600.0) -> Iterator[tuple[Store, SyncResult]]:
    """The history of output root ``root``, under its lock, synced with the folders first.

    Args:
        root: the output root (the template's ``outputs.root``).
        sync: bring it level with the check-in folders before use.
        create: start a new database when there is none (else a :class:`HistoryError`).
        timeout_s: how long to wait for another holder of the lock.

    Yields:
        The open :class:`Store` and what the sync changed.

    Raises:
        HistoryError: the database cannot be opened or read (the message says to rebuild it).
        OutputError: the lock cannot be taken.
    """
    root = Path(root)
    if not root.is_dir():
        raise HistoryError(f"{root}: output root not found (no check-ins here yet)")
    confine(root)
    with file_lock(history_lock(root), timeout_s=timeout_s):
        path = history_db(root)
        _clear_stale(path)
        con = _connect(path, create=create)
        try:
            store = Store(root, con)
            result = store.sync() if sync else SyncResult()
            yield store, result
        finally:
            con.close()


# --- sync and rebuild ------------------------------------------------------------------

def _insert(con: duckdb.DuckDBPyConnection, rows: CheckinRows) -> None:
    import pyarrow as pa

    for table in ("checkins", "runs", "metrics", "verdicts"):
        cols = getattr(rows, table)
        if not next(iter(cols.values())):
            continue
        con.register("new_rows", pa.table(cols))
        try:
            con.execute(f"INSERT INTO {table} SELECT * FROM new_rows")
        finally:
            con.unregister("new_rows")
    if rows.params["params_sha256"]:
        con.register("new_rows", pa.table(rows.params))
        try:
            con.execute("INSERT INTO params SELECT * FROM new_rows "
                        "WHERE params_sha256 NOT IN (SELECT params_sha256 FROM params)")
        finally:
            con.unregister("new_rows")


def _night_ok(text: str) -> str | None:
    try:
        date.fromisoformat(text)
        return None
    except ValueError:
        return f"manifest date {text!r} is not YYYY-MM-DD"


def _sync(store: Store) -> SyncResult:
    duckdb = _duckdb()
    con = store.con
    result = SyncResult()
    disk = {folder_key(store.root, f): f for f in checkins_under(store.root)}
    have: dict[str, str] = {}
    for key, fp in store.query("SELECT checkin_key, fingerprint FROM checkins UNION ALL "
                               "SELECT checkin_key, fingerprint FROM skipped"):
        have[key] = fp
    prints: dict[str, str] = {}  # folders to (re)load -> their new fingerprint
    touched: dict[str, str] = {}  # times moved, bytes the same: only the stored key is renewed
    for key, folder in disk.items():
        fp = _changed(have.get(key), folder, fingerprint(folder))
        if fp is None:
            continue
        if key in have and have[key].partition("#")[2] == fp.partition("#")[2]:
            touched[key] = fp
        else:
            prints[key] = fp
    stale = sorted(k for k in have if k not in disk or k in prints)
    new = sorted(prints)
    result.checkins = len(disk)
    if not stale and not new and not touched:
        return result
    try:
        con.execute("BEGIN TRANSACTION")
        for key, fp in touched.items():
            for table in ("checkins", "skipped"):
                con.execute(f"UPDATE {table} SET fingerprint = ? WHERE checkin_key = ?", [fp, key])
        if stale:
            con.register("gone", _key_table(stale))
            for table in PER_CHECKIN:
                con.execute(f"DELETE FROM {table} WHERE checkin_key IN (SELECT checkin_key FROM gone)")
            con.unregister("gone")
        for key in new:
            try:
                checkin = load_checkin(disk[key], verify_figures=False)
                why = _night_ok(checkin.manifest.date)
            except CheckinError as err:
                why = str(err)
            if why is not None:
                why = why.replace(str(disk[key]), key)  # the same words wherever the root is
                con.execute("INSERT INTO skipped VALUES (?, ?, ?)", [key, prints[key], why])
                result.skipped.append((key, why))
                continue
            _insert(con, checkin_rows(checkin, key, prints[key]))
            result.added.append(key)
        if stale:
            con.execute("DELETE FROM params WHERE params_sha256 NOT IN (SELECT params_sha256 FROM runs)")
        con.execute("COMMIT")
        con.execute("CHECKPOINT")  # the journal folded in: the file alone is the history
    except duckdb.Error as err:
        with contextlib.suppress(duckdb.Error):
            con.execute("ROLLBACK")
        raise HistoryError(f"{store.path}: cannot append to the history ({_why(err)}); {REBUILD_HINT}") from err
    result.removed = [k for k in stale if k not in disk]
    return result


def _key_table(keys: list[str]) -> Any:
    import pyarrow as pa

    return pa.table({"checkin_key": keys})


def _clear_stale(path: Path) -> None:
    """Remove what a killed rebuild left beside ``path``: its temp database and that one's
    journal and spill folder (``.<name>.XXXX.tmp``, ``.tmp.wal``, ``.tmp.tmp/``). Only under the
    lock every writer takes."""
    clear_stale_temps(path)
    for p in path.parent.glob(f".{glob.escape(path.name)}.*.tmp.*"):
        with contextlib.suppress(OSError):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.is_file() or p.is_symlink():
                p.unlink()


def rebuild(root: Path, *, timeout_s: float = 600.0) -> SyncResult:
    """Write the history of ``root`` anew from its check-in folders and rename it in.

    The new database is built in a temp file beside the old one; the old one (and its
    journal) is replaced only once the new one is complete, so a kill leaves the old one.

    Raises:
        HistoryError: the new database cannot be written.
        OutputError: the lock cannot be taken, the folder cannot be written.
    """
    root = Path(root)
    if not root.is_dir():
        raise HistoryError(f"{root}: output root not found (no check-ins here yet)")
    path = history_db(root)
    confine(root)
    with file_lock(history_lock(root), timeout_s=timeout_s):
        _clear_stale(path)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=root)
        os.close(fd)
        tmp = Path(tmp_name)
        tmp.unlink()  # DuckDB starts a database only where there is no file
        try:
            con = _connect(tmp, create=True)
            try:
                result = Store(root, con).sync()
            finally:
                con.close()
            for leftover in (Path(f"{tmp}.wal"),):
                leftover.unlink(missing_ok=True)
            # the old journal goes first: the new file must never meet it
            Path(f"{path}.wal").unlink(missing_ok=True)
            os.replace(tmp, path)
        except OSError as err:
            raise OutputError(f"{path}: cannot write the rebuilt history: {err.strerror or err}") from err
        finally:
            for p in (tmp, Path(f"{tmp}.wal")):
                with contextlib.suppress(OSError):
                    if p.exists():
                        p.unlink() if p.is_file() else shutil.rmtree(p)
    return result


def table_contents(store: Store) -> dict[str, list[tuple[Any, ...]]]:
    """Every table's rows, sorted (to compare two databases; the fingerprints included)."""
    out = {}
    for name in TABLES:
        rows = store.query(f"SELECT * FROM {name}")
        out[name] = sorted(rows, key=lambda r: tuple("" if x is None else str(x) for x in r))
    return out
