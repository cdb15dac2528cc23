"""The history store: synced with the check-in folders (added, reloaded, removed, skipped), equal
to a rebuild, and a database that cannot be read is one line with the way out."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from history_synth import write_checkin

from analysis.cli import main as cli_main
from analysis.contract.layout import history_db
from analysis.history import series
from analysis.history.store import STORE_VERSION, HistoryError, open_store, rebuild, table_contents


def _night(i: int) -> str:
    return f"2026-03-{i + 1:02d}"


def _world(root: Path, nights: int = 6) -> list[Path]:
    out = []
    for i in range(nights):
        runs = {"inc": [{"a": 1.0 + 0.01 * i, "b": 10.0}, {"a": 1.02 + 0.01 * i, "b": 10.5}],
                "cand": [{"a": 2.0, "b": None}]}
        out.append(write_checkin(root, _night(i), runs, params={"inc": {"k": 1}, "cand": {"k": 2}}))
    return out


def _contents(root: Path) -> dict:
    with open_store(root, sync=False, create=False) as (store, _):
        return table_contents(store)


def _rebuilt(root: Path, tmp_path: Path) -> dict:
    """A rebuild's tables, from a copy of the folders (the original database stays as it is)."""
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("history.duckdb*", ".history*"), copy_function=shutil.copy2)
    rebuild(copy)
    with open_store(copy, sync=False, create=False) as (store, _):
        rows = table_contents(store)
    return {t: [tuple(x for x in r if not (isinstance(x, str) and x.count("|") == 3)) for r in rs] for t, rs in rows.items()}


def _strip_prints(rows: dict) -> dict:
    return {t: [tuple(x for x in r if not (isinstance(x, str) and x.count("|") == 3)) for r in rs] for t, rs in rows.items()}


def test_sync_adds_reloads_removes_and_equals_a_rebuild(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    folders = _world(root)
    with open_store(root) as (store, synced):
        assert len(synced.added) == 6 and synced.removed == [] and synced.skipped == []
        assert store.query("SELECT count(*) FROM metrics")[0][0] == 6 * 6
        assert store.query("SELECT count(*) FROM params")[0][0] == 2  # one row per distinct parameter set
        # the flat record of the issue: night, id, experiment, template hash, code commit, params, value ...
        row = store.query("""SELECT CAST(night AS VARCHAR), checkin_id, experiment, template_sha256, code_commit, params,
                                    variant, seed, regime, metric, value, unit FROM metric_records
                             WHERE variant = 'inc' AND metric = 'a' ORDER BY night, seed LIMIT 1""")[0]
        assert row == ("2026-03-01", "checkin_AM0100", "exp", "t0" * 32, "c0" * 20, '{"k":1}', "inc", "0", "mode=a",
                       "a", 1.0, "m")
    with open_store(root) as (_, again):
        assert again.added == [] and again.removed == []
    # a folder rewritten (checked in again) is reloaded; a deleted one removed
    write_checkin(root, _night(2), {"inc": [{"a": 5.0, "b": 1.0}]})
    import shutil

    shutil.rmtree(folders[4])
    with open_store(root) as (store, synced):
        assert synced.added == [folders[2].relative_to(root).as_posix()]
        assert synced.removed == [folders[4].relative_to(root).as_posix()]
        hist = series.load(store, "exp", metrics=["a"])
        assert [n.night for n in hist.nights] == [_night(i) for i in (0, 1, 2, 3, 5)]
        assert hist.levels["inc", "a"][2] == 5.0
    assert _strip_prints(_contents(root)) == _rebuilt(root, tmp_path)


def test_levels_are_the_mean_of_the_usable_runs_with_their_spread(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    _world(root, 3)
    with open_store(root) as (store, _):
        hist = series.load(store, "exp")
    assert hist.variants == ["inc", "cand"] and hist.metrics == ["a", "b"]
    for i in range(3):
        a = [1.0 + 0.01 * i, 1.02 + 0.01 * i]
        assert hist.levels["inc", "a"][i] == pytest.approx(math.fsum(a) / 2, rel=1e-15)
        assert hist.variances["inc", "a"][i] == pytest.approx((a[1] - a[0]) ** 2 / 2, rel=1e-9)
        assert hist.counts["inc", "a"][i] == 2
    assert math.isnan(hist.levels["cand", "b"][0]) and hist.counts["cand", "b"][0] == 0  # no usable value
    assert math.isnan(hist.variances["cand", "a"][0])  # one run: no spread


def test_the_last_complete_checkin_of_a_night_stands_for_it(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    write_checkin(root, _night(0), {"inc": [{"a": 1.0}]}, hour=1)
    write_checkin(root, _night(0), {"inc": [{"a": 2.0}]}, hour=3)
    partial = write_checkin(root, _night(0), {"inc": [{"a": 9.0}]}, hour=5, partial=True)
    with open_store(root) as (store, _):
        assert series.load(store, "exp").levels["inc", "a"].tolist() == [2.0]
        pinned = series.load(store, "exp", pin=partial.relative_to(root).as_posix())
        assert pinned.levels["inc", "a"].tolist() == [9.0]


def test_an_unreadable_checkin_is_skipped_once_with_its_reason(tmp_path: Path, capsys) -> None:
    root = tmp_path / "logs"
    folders = _world(root, 4)
    (folders[1] / "metrics.json").write_text("{ not json")
    with open_store(root) as (store, synced):
        ((key, why),) = synced.skipped
        assert key == folders[1].relative_to(root).as_posix() and "/metrics.json: not valid JSON" in why and why.startswith(key)
        assert len(series.nights(store, "exp")) == 3
    with open_store(root) as (_, again):
        assert again.skipped == [] and again.added == []
    assert _strip_prints(_contents(root)) == _rebuilt(root, tmp_path)
    assert cli_main(["history", "--root", str(root), "--experiment", "exp", "--no-figures"]) == 0


def test_a_corrupt_database_is_one_line_naming_the_rebuild(tmp_path: Path, capsys) -> None:
    root = tmp_path / "logs"
    _world(root, 4)
    assert cli_main(["history", "--root", str(root), "--no-figures"]) == 0
    db = history_db(root)
    db.write_bytes(b"this is not a database" * 100)
    capsys.readouterr()
    assert cli_main(["history", "--root", str(root), "--no-figures"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(db) in err and "checkin history --rebuild" in err, err
    assert db.read_bytes() == b"this is not a database" * 100  # never replaced behind the user's back
    assert cli_main(["history", "--root", str(root), "--rebuild"]) == 0
    assert cli_main(["history", "--root", str(root), "--json", "--no-figures"]) == 0
    out = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    assert out["nights"] == [_night(i) for i in range(4)]


def test_another_store_version_is_refused_with_the_rebuild_hint(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    _world(root, 2)
    with open_store(root) as (store, _):
        store.con.execute("UPDATE meta SET value = '0' WHERE key = 'store_version'")
    with pytest.raises(HistoryError, match=rf"store version 0, this tool writes version {STORE_VERSION}.*--rebuild"):
        with open_store(root):
            pass


def test_bad_names_and_dates_are_one_line(tmp_path: Path, capsys) -> None:
    root = tmp_path / "logs"
    _world(root, 2)
    for args, wanted in ((["--metric", "aa"], "metric 'aa' is not in the history of exp (did you mean 'a'?)"),
                         (["--variant", "inc2"], "variant 'inc2' is not in the history of exp (did you mean 'inc'?)"),
                         (["--experiment", "exq"], "no check-in of experiment 'exq' in the history (did you mean 'exp'?)"),
                         (["--since", "March"], "--since 'March': expected YYYY-MM-DD"),
                         (["--since", "2027-01-01"], "no complete check-in of 'exp' since 2027-01-01")):
        assert cli_main(["history", "--root", str(root), "--no-figures", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and wanted in err, err
    assert cli_main(["history", "--root", str(tmp_path / "nowhere")]) == 2
    assert "output root not found" in capsys.readouterr().err
