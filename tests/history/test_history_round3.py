"""Hostile and unlucky inputs, round three (issue 25): the history store.

Each test names its finding and fails on the code before its fix (checked against 1c1e135)."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from history_synth import write_checkin

from analysis.cli import main as cli_main
from analysis.contract.layout import history_db
from analysis.errors import CheckinError
from analysis.history.store import open_store, rebuild, table_contents


def _world(root: Path, nights: int = 3) -> list[Path]:
    return [write_checkin(root, f"2026-03-{i + 1:02d}", {"inc": [{"a": 1.0 + i, "b": 10.0}], "cand": [{"a": 2.0}]})
            for i in range(nights)]


def _value(root: Path, folder: Path, variant: str, metric: str) -> float:
    with open_store(root) as (store, _):
        (row,) = store.query("SELECT value FROM metrics WHERE checkin_key = ? AND variant = ? AND metric = ?",
                             [folder.relative_to(root).as_posix(), variant, metric])
        return float(row[0])


def test_finding_a_same_size_edit_with_its_mtime_kept_is_reloaded_by_the_history(tmp_path: Path) -> None:
    """Finding: a same-size edit of a check-in's metrics.json with its mtime kept was never
    reloaded by the history until ``--rebuild`` (the fingerprint was size, mtime and inode: the
    pattern the result cache had, fixed there by hashing). The content decides now (its sha256,
    read whenever the file's size, times or inode moved: an edit always moves its ctime), and
    after the sync the store equals a rebuild."""
    root = tmp_path / "logs"
    folders = _world(root)
    assert _value(root, folders[1], "inc", "a") == 2.0
    metrics = folders[1] / "metrics.json"
    st = metrics.stat()
    text = metrics.read_text()
    assert text.count('"value": 2.0') == 2  # inc's a and cand's a on night 2
    metrics.write_text(text.replace('"value": 2.0', '"value": 7.0', 1))
    os.utime(metrics, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert (metrics.stat().st_size, metrics.stat().st_mtime_ns, metrics.stat().st_ino) == \
        (st.st_size, st.st_mtime_ns, st.st_ino)
    with open_store(root) as (store, synced):
        assert synced.added == [folders[1].relative_to(root).as_posix()]
        synced_rows = table_contents(store)
    assert _value(root, folders[1], "inc", "a") == 7.0
    copy = tmp_path / "copy"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("history.duckdb*", ".history*"))
    rebuild(copy)
    with open_store(copy, sync=False, create=False) as (store, _):
        rebuilt = table_contents(store)
    strip = {t: [tuple(x for x in r if not (isinstance(x, str) and "#" in x)) for r in rows] for t, rows in rebuilt.items()}
    assert strip == {t: [tuple(x for x in r if not (isinstance(x, str) and "#" in x)) for r in rows]
                     for t, rows in synced_rows.items()}


def test_a_folder_touched_but_not_changed_is_not_reloaded(tmp_path: Path) -> None:
    """The other side of deciding by content: new times on the same bytes (a ``touch``, a copy
    back from a backup) renew the stored key without reloading the folder's rows."""
    root = tmp_path / "logs"
    folders = _world(root)
    with open_store(root):
        pass
    os.utime(folders[0] / "runs.json")
    with open_store(root) as (store, synced):
        assert synced.added == [] and synced.removed == []
        (fp,) = store.query("SELECT fingerprint FROM checkins WHERE checkin_key = ?", [folders[0].relative_to(root).as_posix()])
    with open_store(root) as (_, again):
        assert again.added == []
    assert "#" in fp[0]


def _outside_db(tmp_path: Path) -> Path:
    other = tmp_path / "elsewhere"
    other.mkdir()
    return other / "someone_elses.duckdb"


@pytest.mark.parametrize("dangling", [False, True], ids=["existing", "dangling"])
def test_finding_history_duckdb_as_a_symlink_leaving_the_root_is_refused(tmp_path: Path, dangling: bool) -> None:
    """Finding: the history's paths were not confined to the output root (day folders, reports and
    the wiki are): ``history.duckdb`` as a symlink made the append rewrite a database elsewhere,
    and a dangling one created it there. Both are refused in one line before anything is written."""
    root = tmp_path / "logs"
    _world(root)
    target = _outside_db(tmp_path)
    if not dangling:
        rebuild(root)
        os.replace(history_db(root), target)
        before = target.read_bytes()
    history_db(root).symlink_to(target)
    with pytest.raises(CheckinError, match=r"history\.duckdb: history database resolves to .*outside"):
        with open_store(root):
            pass
    assert (target.read_bytes() == before) if not dangling else not target.exists()
    with pytest.raises(CheckinError, match="outside"):
        rebuild(root)
    assert (target.read_bytes() == before) if not dangling else not target.exists()


def test_finding_a_symlinked_history_experiment_folder_does_not_take_the_trends_elsewhere(tmp_path: Path,
                                                                                         capsys) -> None:
    """Finding: ``history/<experiment>`` as a symlink put the trend figures outside the root. Now
    ``checkin history`` refuses it in one line; nothing is written there."""
    root = tmp_path / "logs"
    _world(root)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (root / "history").mkdir()
    (root / "history" / "exp").symlink_to(outside)
    code = cli_main(["history", "--root", str(root), "--experiment", "exp"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "history figures folder resolves to" in err, err
    assert list(outside.iterdir()) == []
    (root / "history" / "exp").unlink()
    assert cli_main(["history", "--root", str(root), "--experiment", "exp"]) == 0
    assert json.loads((root / "history" / "exp" / "trends.json").read_text())["png"] == "trends.png"
