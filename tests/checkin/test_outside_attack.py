"""Issue 16's findings outside the reader, one test each (the reader's are tests/ingest/test_hostile.py;
a campaign killed while simulated is tests/demo/test_demo_staging.py; two check-ins of one minute
are tests/hardening/test_faults.py::test_two_dated_checkins_of_one_day_at_once).

Each test names its finding and fails on the code before its fix."""
from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis.checkin.orchestrator import run_checkin
from analysis.cli import EXIT_ERROR
from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.fsutil import file_lock
from analysis.provenance import REPO_ROOT
from analysis.resources import DEMO_TEMPLATE

VARIANTS = ("incumbent", "low_onset", "incumbent_off", "low_onset_off")


@pytest.fixture()
def logs(demo_logs: Path, tmp_path: Path) -> Path:
    sub = tmp_path / "logs_in"
    sub.mkdir()
    for v in VARIANTS:
        shutil.copy(demo_logs / f"{v}.mcap", sub / f"{v}.mcap")
    return sub


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_finding_in_place_edit_with_kept_mtime_is_not_hidden_by_the_result_cache(logs: Path, tmp_path: Path) -> None:
    """A byte changed in the middle of a log, its size and mtime kept (``cp -p``, ``rsync -t``,
    bit rot): the check-in names the file's real sha256 and equals a check-in without cache,
    not the cached result of the old bytes."""
    cache = tmp_path / "cache"
    first = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c1", cache_dir=cache, jobs=1, progress=False)
    log = logs / "low_onset.mcap"
    st = log.stat()
    data = bytearray(log.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(b ^ 0xFF for b in data[mid:mid + 64])
    log.write_bytes(bytes(data))
    os.utime(log, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert log.stat().st_size == st.st_size and log.stat().st_mtime_ns == st.st_mtime_ns
    cached = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c2", cache_dir=cache, jobs=1, progress=False)
    fresh = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c3", cache_dir=False, jobs=1, progress=False)
    entry = {e.variant: e for e in cached.manifest.logs}["low_onset"]
    assert entry.sha256 == _sha(log) != {e.variant: e for e in first.manifest.logs}["low_onset"].sha256
    assert [r.to_dict() for r in cached.runs] == [r.to_dict() for r in fresh.runs]
    assert [r.to_dict() for r in cached.records] == [r.to_dict() for r in fresh.records]
    assert {r.variant: r.status for r in cached.runs}["low_onset"] == "damaged"  # the flipped bytes are found


def test_finding_byte_identical_copies_are_one_run_said_once(logs: Path, tmp_path: Path, capsys) -> None:
    """Two byte-identical copies of a log would double a claim's evidence: one run, one line."""
    shutil.copy(logs / "low_onset.mcap", logs / "zz_copy_of_low_onset.mcap")
    res = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False)
    err = capsys.readouterr().err
    assert sorted(r.variant for r in res.runs) == sorted(VARIANTS)
    assert err.count("zz_copy_of_low_onset.mcap: skipped, byte-identical to") == 1
    assert any("byte-identical" in n for n in res.notes)


def test_finding_unreadable_log_fails_alone_with_one_line(logs: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    """A log this user may not read (EACCES; faked, the suite may run as root) is checked in as a
    failed run with one line naming it; the other runs are checked in, no traceback."""
    bad = str(logs / "incumbent_off.mcap")
    real_open, real_os_open = open, os.open

    def deny(path, *a, **k):
        if os.fspath(path) == bad:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), bad)
        return real_open(path, *a, **k)

    def deny_os(path, *a, **k):
        if os.fspath(path) == bad:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), bad)
        return real_os_open(path, *a, **k)

    monkeypatch.setattr("builtins.open", deny)
    monkeypatch.setattr(os, "open", deny_os)
    code = cli_main(["run", "--logs", str(logs), "--out", str(tmp_path / "c"), "--no-cache", "--jobs", "1",
                     "--allow-partial"])
    err = capsys.readouterr().err
    assert code == 0 and "Traceback" not in err
    runs = {r.variant: r for r in load_checkin(tmp_path / "c").runs}
    assert runs["incumbent_off"].status == "failed" and runs["incumbent"].status == "ok"
    assert runs["incumbent_off"].reasons == (f"{bad}: cannot be read (permission denied)",)
    assert err.count(f"{bad}: cannot be read (permission denied)") == 1


def test_finding_sparse_8_gib_non_mcap_is_refused_without_hashing(logs: Path, tmp_path: Path) -> None:
    """An 8 GiB sparse ``.mcap`` that is not MCAP: its magic is read (8 bytes) before any hash, so
    it fails alone in well under a second, instead of 64 s of hashing zeros."""
    sparse = logs / "huge.mcap"
    with open(sparse, "wb") as fh:
        fh.truncate(8 << 30)
    t0 = time.perf_counter()
    res = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=tmp_path / "cache", jobs=1,
                      progress=False, allow_partial=True)
    runs = {r.variant: r for r in res.runs}
    assert runs["huge"].status == "failed" and "not an MCAP file" in runs["huge"].reasons[-1]
    assert runs["huge"].sha256 is None and {e.variant: e.sha256 for e in res.manifest.logs}["huge"] is None
    # the four real logs are read in full; the sparse file would add ~60 s if hashed
    assert time.perf_counter() - t0 < 30


def test_finding_skipped_entries_of_the_logs_folder_are_said_once(logs: Path, tmp_path: Path, capsys) -> None:
    """A FIFO, a folder and a symlink loop matching the glob are skipped, each said once."""
    os.mkfifo(logs / "pipe.mcap")
    (logs / "folder.mcap").mkdir()
    (logs / "loop.mcap").symlink_to(logs / "loop.mcap")
    res = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False)
    err = capsys.readouterr().err
    assert sorted(r.variant for r in res.runs) == sorted(VARIANTS)
    for name, why in (("pipe.mcap", "a FIFO"), ("folder.mcap", "a folder"), ("loop.mcap", "a broken or looping symlink")):
        assert err.count(f"{logs / name}: skipped, {why}") == 1, err


def test_finding_a_fifo_given_as_the_template_is_refused_not_waited_on(tmp_path: Path) -> None:
    """``checkin run FIFO`` used to block forever in the read: now one line, exit 2, at once."""
    fifo = tmp_path / "checkin.yaml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "analysis.cli", "run", str(fifo)], cwd=REPO_ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == EXIT_ERROR and time.perf_counter() - t0 < 30
    assert out.stderr.strip() == f"checkin run: error: {fifo}: not a regular file (a FIFO, socket or device); " \
                                 "a YAML file is needed"


def test_finding_staging_left_by_a_killed_checkin_of_another_minute_is_removed(logs: Path, tmp_path: Path) -> None:
    """A check-in killed at 01:00 leaves ``.checkin_AM0100.<x>`` (staging) and a swapped-out
    ``.checkin_AM0100.old-<x>``; the check-in of 02:00 in the same run folder removes them, but
    not the staging folder of a check-in that is still running (its lock is held)."""
    root = tmp_path / "out"
    text = DEMO_TEMPLATE.read_text().replace("  root: logs", f"  root: {root}", 1)
    template = tmp_path / "t.yaml"
    template.write_text(text)
    first = run_checkin(template, logs=logs, cache_dir=tmp_path / "cache", jobs=1, date="2026-12-14", progress=False)
    run = first.checkin_dir.parent
    dead = [run / ".checkin_AM0100.k1ll3d", run / ".checkin_AM0100.old-999"]
    live = run / ".checkin_AM0130.r4nn1ng"
    for p in (*dead, live):
        (p / "figures").mkdir(parents=True)
        (p / "manifest.json").write_text("{}")
    with file_lock(run / ".checkin_AM0130.lock"):  # a check-in of 01:30 still writing
        second = run_checkin(template, logs=logs, cache_dir=tmp_path / "cache", jobs=1, date="2026-12-14",
                             progress=False)
    assert second.checkin_dir != first.checkin_dir
    assert [p for p in dead if p.exists()] == [] and live.is_dir()
    assert json.loads((first.checkin_dir / "manifest.json").read_text())["checkin_id"] == first.checkin_dir.name


def test_finding_two_adjudications_in_one_second_the_second_killed_between_ledgers(logs: Path, tmp_path: Path,
                                                                                    monkeypatch) -> None:
    """Two adjudications stamped the same second, the second killed after claims.jsonl and before
    CLAIMS.md: the next one repairs CLAIMS.md from the journal by the adjudication's unique id
    (matching by time and claim id took the second's entries for already written)."""
    import analysis.report.claims as claims
    from analysis.fsutil import append_locked_many

    ck = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False)
    monkeypatch.setattr(claims, "now_iso", lambda: "2026-12-14T01:00:00+00:00")
    claims.adjudicate(ck.checkin_dir)

    class Killed(BaseException):
        pass

    def killed_between(appends, also=None):  # claims.jsonl renamed in, then the process dies
        twin = next(p for p in appends if p.name == "claims.jsonl")
        append_locked_many({twin: appends[twin]})
        raise Killed

    monkeypatch.setattr(claims, "append_locked_many", killed_between)
    with pytest.raises(Killed):
        claims.adjudicate(ck.checkin_dir)
    monkeypatch.setattr(claims, "append_locked_many", append_locked_many)
    claims.adjudicate(ck.checkin_dir)
    ledger_dir = load_checkin(ck.checkin_dir).ledger_dir
    jsonl = [json.loads(x) for x in (ledger_dir / "claims.jsonl").read_text().splitlines()]
    md = (ledger_dir / "CLAIMS.md").read_text()
    ids = list(dict.fromkeys(r["adjudication_id"] for r in jsonl))
    assert len(ids) == 3 and len({r["time"] for r in jsonl}) == 1
    per_adjudication = len(jsonl) // 3  # one CLAIMS.md section per verdict, each naming its adjudication
    assert [md.count(f"<!-- adjudication {i} -->") for i in ids] == [per_adjudication] * 3
