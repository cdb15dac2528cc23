"""The history at scale (issue 14): a year of nights x 180 runs x 30 metrics (about 2M records).

Writes the year as check-in folders (through the contract's documents, like the tests; cached
in bench/data/history/, git-ignored), builds the store from the first 364 nights, then times:

- a night's append: the 365th night's folder synced into the store (what the nightly's append
  does before its note), the history step (``analysis.history.night.append``: the sync, the steps
  of every variant's summary metrics over the year, since last night, ``history.json``) and the
  nightly's whole history step (that, and the trend figure drawn), each from a copy of the
  364-night database;
- ``checkin history`` of the experiment with its figures: in this process (the handler, imports
  warm) and as a whole process (interpreter start and imports included), the figures drawn
  (their sidecar deleted first) and found drawn from the same data (what follows a nightly);
- the same append and query on SQLite (the standard library's), with the same tables and an
  index, for the choice of engine.

Run: ``.venv/bin/python bench/bench_history.py --repeats 7`` (``--nights N`` for a smaller year).
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import shutil
import sqlite3
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "history"))

from history_synth import write_checkin  # noqa: E402

from analysis.cli import main as cli_main  # noqa: E402
from analysis.contract.layout import checkins_under, history_db  # noqa: E402
from analysis.history.night import append  # noqa: E402
from analysis.history.store import open_store, rebuild  # noqa: E402

VARIANTS = [f"variant_{i}" for i in range(9)]
SEEDS = 20
METRICS = [f"metric_{i:02d}" for i in range(30)]
SUMMARY = METRICS[:8]


def _night(i: int) -> str:
    from datetime import date, timedelta

    return (date(2026, 1, 1) + timedelta(days=i)).isoformat()


def make_year(root: Path, nights: int) -> None:
    """The year's check-in folders (skipped when already there); a step on night 200 for variant_3."""
    import numpy as np

    have = len(list(checkins_under(root))) if root.is_dir() else 0
    if have == nights:
        return
    shutil.rmtree(root, ignore_errors=True)
    rng = np.random.default_rng(2026)
    base = {f"controller.p{k:02d}": float(k) for k in range(50)}
    t0 = time.perf_counter()
    for i in range(nights):
        runs = {}
        params = {}
        for v, variant in enumerate(VARIANTS):
            shift = 1.25 if (variant == "variant_3" and i >= 200) else 1.0
            levels = (1.0 + v) * np.array([shift if j < 3 else 1.0 for j in range(len(METRICS))])
            values = levels * (1.0 + 0.01 * rng.standard_normal((SEEDS, len(METRICS))))
            runs[variant] = [dict(zip(METRICS, map(float, row), strict=True)) for row in values]
            params[variant] = {**base, "controller.gain": 0.4 if shift != 1.0 else 0.5}
        write_checkin(root, _night(i), runs, experiment="bench", params=params, summary=SUMMARY)
    print(f"wrote {nights} nights in {time.perf_counter() - t0:.1f} s", file=sys.stderr)


def _date_of(day_folder: str) -> str:
    from datetime import datetime

    return datetime.strptime(day_folder, "logs_%b%d_%y").date().isoformat()


def _median(times: list[float]) -> str:
    return f"{statistics.median(times):.3f} s (min {min(times):.3f}, max {max(times):.3f}, n={len(times)})"


def _restore(db: Path, saved: Path) -> None:
    Path(f"{db}.wal").unlink(missing_ok=True)
    shutil.copyfile(saved, db)


def bench_duckdb(root: Path, repeats: int) -> dict[str, list[float]]:
    folders = sorted(checkins_under(root), key=lambda f: _date_of(f.parents[2].name))
    last = folders[-1]  # the year's last night
    hidden = last.parent / f".{last.name}.hidden"
    if hidden.exists():
        shutil.rmtree(hidden)
    last.rename(hidden)  # the store first holds every night but the last
    try:
        db = history_db(root)
        db.unlink(missing_ok=True)
        t0 = time.perf_counter()
        rebuild(root)
        build = time.perf_counter() - t0
    finally:
        hidden.rename(last)
    saved = root.parent / "history-364.duckdb"
    shutil.copyfile(db, saved)
    out: dict[str, list[float]] = {"build 364 nights (rebuild)": [build], "append: sync the new night": [],
                                   "append: nightly history step (sync, steps, since last night, history.json)": [],
                                   "append: the nightly's whole history step, the trend figure drawn too": [],
                                   "checkin history, in process, figures drawn": [],
                                   "checkin history, whole process, figures drawn": [],
                                   "checkin history, in process, figures unchanged (kept)": [],
                                   "checkin history, whole process, figures unchanged (kept)": []}
    for _ in range(repeats):
        _restore(db, saved)
        t0 = time.perf_counter()
        with open_store(root) as (_, synced):
            assert len(synced.added) == 1
        out["append: sync the new night"].append(time.perf_counter() - t0)
        _restore(db, saved)
        t0 = time.perf_counter()
        note = append(last).note
        out["append: nightly history step (sync, steps, since last night, history.json)"].append(time.perf_counter() - t0)
        _restore(db, saved)
        (root / "history" / "bench" / "trends.json").unlink(missing_ok=True)
        t0 = time.perf_counter()
        append(last, figures=True)
        out["append: the nightly's whole history step, the trend figure drawn too"].append(time.perf_counter() - t0)
    print(f"night {note.night}: {len(note.steps)} step(s) tonight, {note.nights} nights", file=sys.stderr)
    args = ["history", "--root", str(root), "--experiment", "bench"]
    with contextlib.redirect_stdout(io.StringIO()):
        cli_main(args + ["--no-figures"])  # warm: imports, page cache
    sidecar = root / "history" / "bench" / "trends.json"

    def in_process() -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            assert cli_main(args) == 0

    def whole_process() -> None:
        subprocess.run([sys.executable, "-m", "analysis.cli", *args], check=True, stdout=subprocess.DEVNULL,
                       env={**os.environ, "PYTHONPATH": str(REPO)}, cwd=REPO)

    for _ in range(repeats):
        for how, fn in (("in process", in_process), ("whole process", whole_process)):
            sidecar.unlink(missing_ok=True)  # the figures are drawn
            t0 = time.perf_counter()
            fn()
            out[f"checkin history, {how}, figures drawn"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            fn()
            out[f"checkin history, {how}, figures unchanged (kept)"].append(time.perf_counter() - t0)
    with open_store(root, sync=False) as (store, _):
        n = store.query("SELECT count(*) FROM metrics")[0][0]
    out[f"(records in the store: {n})"] = []
    print(f"database: {db.stat().st_size / 1e6:.1f} MB", file=sys.stderr)
    return out


# --- the same on SQLite ----------------------------------------------------------------

SQLITE_SCHEMA = """
CREATE TABLE checkins (checkin_key TEXT, experiment TEXT, night TEXT, finished TEXT, partial INTEGER);
CREATE TABLE metrics (checkin_key TEXT, run TEXT, variant TEXT, seed TEXT, regime TEXT, metric TEXT, value REAL,
                      unit TEXT, status TEXT, n INTEGER);
CREATE INDEX metrics_by_checkin ON metrics (checkin_key, metric);
"""
SQLITE_QUERY = """
WITH chosen AS (SELECT checkin_key, row_number() OVER (ORDER BY night) - 1 AS idx FROM
    (SELECT *, row_number() OVER (PARTITION BY night ORDER BY finished DESC) AS pick FROM checkins
     WHERE experiment = ? AND NOT partial) WHERE pick = 1)
SELECT c.idx, m.variant, m.metric, count(m.value), avg(m.value),
       (sum(m.value * m.value) - sum(m.value) * sum(m.value) / count(m.value)) / (count(m.value) - 1)
FROM metrics m JOIN chosen c ON c.checkin_key = m.checkin_key
WHERE m.value IS NOT NULL AND m.metric IN ({marks}) GROUP BY c.idx, m.variant, m.metric
"""


def bench_sqlite(root: Path, repeats: int) -> dict[str, list[float]]:
    from analysis.contract.folder import load_checkin
    from analysis.history.rows import checkin_rows, folder_key

    path = root.parent / "history.sqlite"
    path.unlink(missing_ok=True)
    con = sqlite3.connect(path)
    con.executescript(SQLITE_SCHEMA)
    folders = sorted(checkins_under(root), key=lambda f: _date_of(f.parents[2].name))

    def insert(folder: Path) -> None:
        rows = checkin_rows(load_checkin(folder, verify_figures=False), folder_key(root, folder), "")
        c = rows.checkins
        con.execute("INSERT INTO checkins VALUES (?, ?, ?, ?, ?)",
                    (c["checkin_key"][0], c["experiment"][0], c["night"][0], c["finished"][0], c["partial"][0]))
        m = rows.metrics
        con.executemany("INSERT INTO metrics VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", zip(*m.values(), strict=True))

    t0 = time.perf_counter()
    for folder in folders[:-1]:
        insert(folder)
    con.commit()
    build = time.perf_counter() - t0
    out: dict[str, list[float]] = {"sqlite: build 364 nights": [build], "sqlite: append the new night": [],
                                   "sqlite: the history query (8 metrics x 9 variants x 365 nights)": []}
    key = folder_key(root, folders[-1])
    for _ in range(repeats):
        t0 = time.perf_counter()
        insert(folders[-1])
        con.commit()
        out["sqlite: append the new night"].append(time.perf_counter() - t0)
        con.execute("DELETE FROM metrics WHERE checkin_key = ?", (key,))
        con.execute("DELETE FROM checkins WHERE checkin_key = ?", (key,))
        con.commit()
    insert(folders[-1])
    con.commit()
    sql = SQLITE_QUERY.format(marks=",".join("?" * len(SUMMARY)))
    for _ in range(repeats):
        t0 = time.perf_counter()
        rows = con.execute(sql, ["bench", *SUMMARY]).fetchall()
        out["sqlite: the history query (8 metrics x 9 variants x 365 nights)"].append(time.perf_counter() - t0)
    assert len(rows) == len(folders) * len(VARIANTS) * len(SUMMARY)
    con.close()
    print(f"sqlite database: {path.stat().st_size / 1e6:.1f} MB", file=sys.stderr)
    return out


def bench_duckdb_query(root: Path, repeats: int) -> dict[str, list[float]]:
    from analysis.history import series

    times = []
    with open_store(root, sync=False) as (store, _):
        for _ in range(repeats):
            t0 = time.perf_counter()
            series.load(store, "bench")
            times.append(time.perf_counter() - t0)
    return {"duckdb: the history query (series.load, same data)": times}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--nights", type=int, default=365)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--data", type=Path, default=REPO / "bench" / "data" / "history")
    args = ap.parse_args()
    root = args.data / "logs"
    make_year(root, args.nights)
    results = {**bench_duckdb(root, args.repeats), **bench_duckdb_query(root, args.repeats),
               **bench_sqlite(root, args.repeats)}
    print(f"{args.nights} nights x {len(VARIANTS) * SEEDS} runs x {len(METRICS)} metrics; load {os.getloadavg()}")
    for what, times in results.items():
        print(f"{what}: {_median(times)}" if times else what)


if __name__ == "__main__":
    main()
