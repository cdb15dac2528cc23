"""A history append (and a rebuild) SIGKILLed at random instants: the database still opens,
holds exactly the history before the append or after it, and after the next sync equals a
rebuild from the check-in folders.

The stage is the real command line in a child process (faultkit: its own process group,
SIGKILL to the group). The append is `checkin history`, which syncs the database with the
folders before it reads: here twenty new nights (thirty runs of thirty metrics each) appear at
once, so the transaction takes long enough for most kills to land inside it.
"""
from __future__ import annotations

import random
import shutil
import sys
from pathlib import Path

import faultkit

from analysis.contract.layout import history_db
from analysis.history.store import open_store, rebuild, table_contents
from analysis.provenance import REPO_ROOT

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "history"))
from history_synth import write_checkin  # noqa: E402

#: the children run this checkout's code, not whatever an editable install points at
ENV = {"PYTHONPATH": str(REPO_ROOT)}
METRICS = [f"m{i:02d}" for i in range(30)]
KILLS = 8


def _nights(root: Path, first: int, count: int) -> None:
    for i in range(first, first + count):
        runs = {f"v{v}": [{m: 1.0 + 0.001 * (i + s + j) for j, m in enumerate(METRICS)} for s in range(5)]
                for v in range(6)}
        write_checkin(root, f"2026-05-{i + 1:02d}", runs, params={f"v{v}": {"k": v} for v in range(6)})


def _contents(root: Path) -> dict:
    with open_store(root, sync=False, create=False) as (store, _):
        return table_contents(store)


def _restore(db: Path, saved: Path) -> None:
    Path(f"{db}.wal").unlink(missing_ok=True)
    shutil.copyfile(saved, db)


def test_a_killed_append_leaves_the_old_or_the_new_history(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    _nights(root, 0, 10)
    args = ["history", "--root", str(root), "--experiment", "exp", "--no-figures"]
    assert faultkit.run(args, cwd=tmp_path, env=ENV).rc == 0
    db = history_db(root)
    saved = tmp_path / "old.duckdb"
    shutil.copyfile(db, saved)
    old = _contents(root)
    _nights(root, 10, 20)
    done = faultkit.run(args, cwd=tmp_path, env=ENV)
    assert done.rc == 0, done.stderr
    new = _contents(root)
    assert len(new["checkins"]) == 30 and len(old["checkins"]) == 10
    rng = random.Random(1414)
    landed = 0
    for k in range(KILLS):
        _restore(db, saved)
        assert _contents(root) == old
        delay = rng.uniform(0.15, done.seconds)
        out = faultkit.run_killed(args, delay, cwd=tmp_path, env=ENV)
        landed += out.rc is None
        assert out.rc in (None, 0), out.stderr
        after_kill = _contents(root)  # it opens (DuckDB replays its journal) ...
        assert after_kill in (old, new), f"kill {k} after {delay:.2f} s: a history between the old and the new"
        with open_store(root) as (_, synced):  # ... and the next sync catches up
            assert len(synced.added) in (0, 20)
        assert _contents(root) == new
    assert landed >= KILLS // 2, f"only {landed} of {KILLS} kills landed before the append finished"
    rebuild(root)
    assert _contents(root) == new, "the synced history differs from a rebuild from the folders"


def test_a_killed_rebuild_leaves_the_old_database(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    _nights(root, 0, 25)
    args = ["history", "--root", str(root), "--rebuild"]
    done = faultkit.run(args, cwd=tmp_path, env=ENV)
    assert done.rc == 0, done.stderr
    db = history_db(root)
    whole = _contents(root)
    rng = random.Random(77)
    for _ in range(4):
        out = faultkit.run_killed(args, rng.uniform(0.2, done.seconds), cwd=tmp_path, env=ENV)
        assert out.rc in (None, 0), out.stderr
        assert _contents(root) == whole  # the old database, or a finished rebuild of the same folders
    with open_store(root):  # the next holder of the lock clears a killed rebuild's temp database
        pass
    assert [p.name for p in root.iterdir() if p.name.startswith(f".{db.name}.")] == []
    assert _contents(root) == whole
