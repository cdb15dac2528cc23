"""Faults: nothing half-written (issue 6).

Each stage (check-in, report, adjudication, placement) runs in a subprocess that is
SIGKILLed, with its whole process group, after a seeded random delay drawn from the stage's
duration measured in the same test. After every kill the world is checked from raw bytes:
every file is complete for its kind; every file is byte-identical to its version before the
stage or after a complete run of it (only files that carry a clock, listed in
:data:`STAMPED`, may differ, and they must still be complete); a check-in folder reads back
whole (load_checkin verifies each figure against the manifest hash) with metrics equal to the
old or the new night; CLAIMS.md and claims.jsonl start with their exact old bytes. Kills are
applied one after another to the same world, so each run also starts from whatever the
previous kill left; at the end a clean re-run must complete and leave the new state.

Also: two concurrent check-ins / adjudications / placements, and a full disk, an
unwritable (ENOTDIR) output folder, an oversized write (RLIMIT_FSIZE): a one-line error,
the previous outputs byte-identical.
"""
from __future__ import annotations

import errno
import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import faultkit
import pytest
from hardening_world import DAY, World, restore

from analysis import cli
from analysis.contract.folder import load_checkin

#: file names that carry a timestamp, so a re-run legitimately changes their bytes (the page:
#: the time it was written, in its provenance)
STAMPED = ("manifest.json", "report.tex", "report.pdf", "verdicts.json", "CLAIMS.md", "claims.jsonl", "index.html")
LEDGERS = ("CLAIMS.md", "claims.jsonl")
#: hidden names a killed stage may leave behind (never read as outputs)
LEFTOVER_PATTERNS = (".tmp", ".compile-", ".checkin_AM", ".old-", ".lock")

DEFAULT_KILLS = 10
HEAVY_KILLS = 40


@dataclass
class Stage:
    name: str
    args: Callable[[World], list[str]]
    after: Callable[[World], None]   # asserts on the new state after a complete run


def _metrics_of(folder: Path) -> list:
    return json.loads((folder / "metrics.json").read_text())


def check_world(w: World, old: dict[str, bytes], new: dict[str, bytes]) -> list[str]:
    """Everything on disk is the old or the new complete version; returns the problems."""
    snap = faultkit.snapshot(w.root)
    problems = [f"{rel}: incomplete file" for rel in faultkit.incomplete_files(snap)]
    for rel, data in snap.items():
        name = Path(rel).name
        if old.get(rel) == data or new.get(rel) == data:
            continue
        if name in STAMPED and (rel in old or rel in new):
            continue  # complete (checked above); its clock differs from both snapshots
        problems.append(f"{rel}: neither the old nor the new bytes")
    for rel in old:
        if rel not in snap and rel in new:
            problems.append(f"{rel}: missing (it exists before and after the stage)")
    for name in LEDGERS:
        rel = f"logs/{DAY}/{name}"
        if rel in old and not snap.get(rel, b"").startswith(old[rel]):
            problems.append(f"{rel}: does not start with its old bytes")
    if f"logs/{DAY}/claims.jsonl" in snap:
        entries = [json.loads(x) for x in snap[f"logs/{DAY}/claims.jsonl"].splitlines()]
        if any("claim_id" not in e or "verdict" not in e for e in entries):
            problems.append("claims.jsonl: an entry without claim_id/verdict")
    for manifest in sorted(w.out_root.glob(f"{DAY}/*/run/checkin_*/manifest.json")):
        folder = manifest.parent
        try:
            ck = load_checkin(folder)
        except Exception as err:  # noqa: BLE001 - any failure is the finding
            problems.append(f"{folder.name}: does not read back: {err}")
            continue
        if [m.to_dict() for m in ck.metrics] not in (w.old_metrics["records"], w.new_metrics["records"]):
            problems.append(f"{folder.name}: metrics.json is neither the old nor the new night")
        runs = {r.run for r in ck.runs}
        if {m.run for m in ck.manifest.logs} != runs or {m.run for m in ck.metrics} != runs:
            problems.append(f"{folder.name}: manifest, runs.json and metrics.json are from different runs")
    strange = [p for p in faultkit.hidden_leftovers(w.root) if not any(s in p for s in LEFTOVER_PATTERNS)]
    problems += [f"{p}: unexpected hidden file" for p in strange]
    return problems


def _after_checkin(w: World) -> None:
    assert _metrics_of(w.checkin) == w.new_metrics
    stale = [p.name for p in w.checkin.parent.glob(f".{w.checkin.name}.*") if p.is_dir()]
    assert stale == [], f"staging folders left after a complete re-run: {stale}"


def _after_report(w: World) -> None:
    (rep,) = w.checkin.parent.glob("reports/run_*/report.pdf")
    assert faultkit.pdf_complete(rep.read_bytes())
    assert not list(rep.parent.glob(".compile-*")), "compile folders left after a complete re-run"


def ledger_keys(w: World) -> tuple[list, list]:
    """(time, claim id) of every CLAIMS.md entry and of every claims.jsonl record, in order."""
    md = re.findall(r"(?m)^## (\S+) `([^`]*)`", (w.day / "CLAIMS.md").read_text())
    jsonl = [(e["time"], e["claim_id"]) for e in map(json.loads, (w.day / "claims.jsonl").read_text().splitlines())]
    return md, jsonl


def _after_adjudicate(w: World) -> None:
    md, jsonl = ledger_keys(w)
    assert md == jsonl, "CLAIMS.md and claims.jsonl do not hold the same adjudications in the same order"
    entries = [json.loads(x) for x in (w.day / "claims.jsonl").read_text().splitlines()]
    mine = [e for e in entries if e["checkin_id"] == json.loads((w.checkin / "manifest.json").read_text())["checkin_id"]]
    assert len(mine) >= 2 * 3, "the re-run's adjudication is not in claims.jsonl"


def _after_place(w: World) -> None:
    out = w.cli("wiki-check", "--wiki", str(w.wiki), "--checkin", str(w.new_checkin))
    assert out.rc == 0, out.stdout + out.stderr
    assert "checkin_AM0200" in (w.wiki / "onset_footgun.md").read_text()


STAGES = {
    "checkin": Stage("checkin", lambda w: w.checkin_args(), _after_checkin),
    "report": Stage("report", lambda w: ["report", str(w.checkin)], _after_report),
    "adjudicate": Stage("adjudicate", lambda w: ["adjudicate", str(w.checkin)], _after_adjudicate),
    "place": Stage("place", lambda w: ["place", str(w.new_checkin), "--wiki", str(w.wiki)], _after_place),
}


def kill_campaign(w: World, proto: Path, stage: Stage, kills: int, seed: int) -> None:
    """Measure the stage, then kill it ``kills`` times at seeded random delays; re-run."""
    old = faultkit.snapshot(w.root)
    full = w.cli(*stage.args(w))
    assert full.rc == 0, full.stderr
    new = faultkit.snapshot(w.root)
    assert check_world(w, old, new) == []
    restore(w, proto)
    rng = random.Random(seed)
    landed = 0
    for i in range(kills):
        delay = rng.uniform(0.0, 0.9 * full.seconds)
        out = faultkit.run_killed(stage.args(w), delay, cwd=w.root)
        landed += out.rc is None
        assert out.rc in (None, 0), f"kill {i}: the stage failed on its own: {out.stderr[-1500:]}"
        problems = check_world(w, old, new)
        assert problems == [], f"{stage.name}, seed {seed}, kill {i} after {delay:.2f} s: {problems}"
    # a run may be quicker than the measured one on a quieter machine; most kills still land
    assert landed >= kills // 4, f"only {landed} of {kills} kills landed before the stage finished"
    final = w.cli(*stage.args(w))
    assert final.rc == 0, f"re-run after the kills failed: {final.stderr[-2000:]}"
    assert check_world(w, old, new) == []
    assert faultkit.hidden_leftovers(w.root) == [], "the re-run did not clear what the kills left"
    stage.after(w)


@pytest.mark.parametrize("stage", list(STAGES))
def test_sigkill_leaves_old_or_new(world: World, world_proto, stage: str) -> None:
    kill_campaign(world, world_proto[1], STAGES[stage], DEFAULT_KILLS, seed=606)


@pytest.mark.heavy
@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("stage", list(STAGES))
def test_sigkill_sweep(world: World, world_proto, stage: str, seed: int) -> None:
    kill_campaign(world, world_proto[1], STAGES[stage], HEAVY_KILLS, seed=seed)


# --- kills on the filesystem boundaries ---------------------------------------------------

def mutation_trace(w: World, args: list[str], tmp: Path) -> list[str]:
    """The file-tree mutations of a complete run of the stage, in order ("<k> <call> <args>")."""
    count_file = tmp / "mutations"
    out = faultkit.run(args, cwd=w.root, env={"BREVE_KILL_AFTER": "0", "BREVE_KILL_COUNT_FILE": str(count_file),
                                               "BREVE_KILL_TRACE": "1", "BREVE_KILLHOOK_DIR": str(faultkit.HERE)})
    assert out.rc == 0, out.stderr[-2000:]
    trace = Path(str(count_file) + ".trace").read_text().splitlines()
    assert len(trace) == int(count_file.read_text())
    return trace


def renames(trace: list[str]) -> list[int]:
    """The mutations that move a file or folder into place."""
    return [int(line.split()[0]) for line in trace if line.split()[1] in ("replace", "rename")]


def boundary_campaign(w: World, proto: Path, stage: Stage, tmp: Path,
                      which: Callable[[list[str]], list[int]]) -> list[int]:
    """Kill the stage right after each chosen mutation (1-based), each time from the old world."""
    old = faultkit.snapshot(w.root)
    args = stage.args(w)
    warm = w.cli(*args)  # fills any cache this code has not filled yet, so every run below is alike
    assert warm.rc == 0, warm.stderr[-2000:]
    restore(w, proto)
    trace = mutation_trace(w, args, tmp)
    n = len(trace)
    new = faultkit.snapshot(w.root)
    ks = which(trace)
    for k in ks:
        restore(w, proto)
        out = faultkit.run(args, cwd=w.root, env={"BREVE_KILL_AFTER": str(k), "BREVE_KILLHOOK_DIR": str(faultkit.HERE)})
        assert out.rc == -signal.SIGKILL, f"mutation {k} of {n}: the stage was not killed ({out.rc}): {out.stderr[-1500:]}"
        problems = check_world(w, old, new)
        assert problems == [], f"{stage.name}: killed after mutation {k} of {n}: {problems}"
    final = w.cli(*args)
    assert final.rc == 0, final.stderr[-2000:]
    assert check_world(w, old, new) == []
    assert faultkit.hidden_leftovers(w.root) == [], "the re-run did not clear what the kills left"
    stage.after(w)
    return ks


#: most boundary kills per stage in the heavy sweep (spread evenly over the candidates)
HEAVY_BOUNDARIES = 24


def at_every_rename(trace: list[str]) -> list[int]:
    """Right after every rename into place and right after the mutation that follows it."""
    ks = sorted({k for r in renames(trace) for k in (r, r + 1) if k <= len(trace)})
    if len(ks) > HEAVY_BOUNDARIES:
        step = len(ks) / HEAVY_BOUNDARIES
        ks = sorted({ks[int(i * step)] for i in range(HEAVY_BOUNDARIES)} | {ks[-1]})
    return ks


@pytest.mark.heavy
@pytest.mark.parametrize("stage", list(STAGES))
def test_sigkill_on_every_rename(world: World, world_proto, stage: str, tmp_path: Path) -> None:
    ks = boundary_campaign(world, world_proto[1], STAGES[stage], tmp_path, at_every_rename)
    assert ks, f"{stage}: no rename in its trace"


def test_adjudication_killed_between_its_ledgers_is_repaired(world: World, world_proto, tmp_path: Path) -> None:
    """Killed right after claims.jsonl is renamed in (before CLAIMS.md): the re-run writes the
    lost CLAIMS.md entry from the journal first, so both ledgers hold the same adjudications."""
    md0, jsonl0 = ledger_keys(world)
    assert md0 == jsonl0 and md0
    ks = boundary_campaign(world, world_proto[1], STAGES["adjudicate"], tmp_path, lambda trace: renames(trace)[:1])
    assert len(ks) == 1
    md, jsonl = ledger_keys(world)
    assert md == jsonl and len(md) == len(md0) + 2 * 3  # the killed run's three claims and the re-run's


def test_checkin_swap_never_leaves_the_folder_missing(world: World, world_proto, tmp_path: Path) -> None:
    """Kill right after each of the last two renames (with a two-step swap: the old folder moved
    aside, then the new one in) and right after the step that follows the last (the clean-up)."""
    def around_swap(trace: list[str]) -> list[int]:
        *_, before_last, last = renames(trace)
        return [before_last, last, last + 1]
    ks = boundary_campaign(world, world_proto[1], STAGES["checkin"], tmp_path, around_swap)
    assert len(ks) == 3


# --- a full disk, a folder that is a file, a size limit -------------------------------------

def cli_error(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    """Run ``analysis.cli.main`` in this process; it must fail with exit 2 and one line."""
    capsys.readouterr()
    rc = cli.main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, f"expected exit 2, got {rc}: {err}"
    errors = [x for x in lines if f"checkin {argv[0]}: error: " in x]
    assert len(errors) == 1 and lines[-1] == errors[0], f"not one error line, last: {err}"
    assert "Traceback" not in err
    return errors[0]


_REAL_FSYNC = os.fsync


class _FailingFsync:
    """os.fsync that fails with ``errno`` from its ``at``-th call on (earlier calls succeed)."""

    def __init__(self, at: int, err: int = errno.ENOSPC) -> None:
        self.at, self.err, self.calls, self.real = at, err, 0, _REAL_FSYNC

    def __call__(self, fd: int) -> None:
        self.calls += 1
        if self.calls >= self.at:
            raise OSError(self.err, os.strerror(self.err))
        self.real(fd)


STAGE_ARGV = {
    "checkin": lambda w: w.checkin_args(),
    "report": lambda w: ["report", str(w.checkin)],
    "adjudicate": lambda w: ["adjudicate", str(w.new_checkin)],
    "place": lambda w: ["place", str(w.new_checkin), "--wiki", str(w.wiki)],
}


@pytest.mark.parametrize("at", [1, 2, 1000])
@pytest.mark.parametrize("stage", list(STAGE_ARGV))
def test_full_disk_keeps_previous_outputs(world: World, world_proto, stage: str, at: int, monkeypatch, capsys) -> None:
    """ENOSPC from the at-th fsync on: one clear line, and every earlier output byte-identical."""
    before = faultkit.snapshot(world.root)
    fsync = _FailingFsync(at)
    monkeypatch.setattr(os, "fsync", fsync)
    argv = STAGE_ARGV[stage](world)
    if at > 1:  # a stage with fewer writes than ``at`` completes: then ENOSPC strikes at its last
        with monkeypatch.context() as m:
            counter = _FailingFsync(10**9)
            m.setattr(os, "fsync", counter)
            assert cli.main(argv) == 0
        restore(world, world_proto[1])
        fsync.at = min(at, counter.calls)
    line = cli_error(argv, capsys)
    assert "disk full" in line and fsync.calls >= fsync.at
    if stage == "checkin":  # the folder the user asked for is named first, not the staging one
        assert line.startswith(f"checkin run: error: {world.checkin}: check-in not written"), line
    after = faultkit.snapshot(world.root)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert changed == [], f"{stage}: ENOSPC at fsync {at} changed {changed}"
    leftovers = [p for p in faultkit.hidden_leftovers(world.root) if not p.endswith(".lock")]
    assert leftovers == [], f"temp files left after a clean failure: {leftovers}"


def _make_file(p: Path) -> Path:
    if p.is_dir():
        import shutil

        shutil.rmtree(p)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("not a folder\n")
    return p


#: stage -> (make a path the stage needs as a folder into a file / a file into a folder, argv)
NOT_A_FOLDER = {
    "checkin-out-parent": (lambda w: _make_file(w.root / "plain"), lambda w: w.checkin_args(out=w.root / "plain" / "ck")),
    "checkin-out-is-file": (lambda w: _make_file(w.root / "plain"), lambda w: w.checkin_args(out=w.root / "plain")),
    "checkin-day-is-file": (lambda w: _make_file(w.out_root / "logs_Dec15_26"),
                            lambda w: ["run", str(w.template), "--logs", str(w.logs_full), "--cache", str(w.cache),
                                       "--jobs", "1", "--date", "2026-12-15"]),
    "report-dir-is-file": (lambda w: _make_file(w.checkin.parent / "reports"), lambda w: ["report", str(w.checkin)]),
    "ledger-is-folder": (lambda w: (w.day / "claims.jsonl").mkdir(exist_ok=True) if not (w.day / "claims.jsonl").exists()
                         else ((w.day / "claims.jsonl").unlink(), (w.day / "claims.jsonl").mkdir()),
                         lambda w: ["adjudicate", str(w.new_checkin)]),
    "wiki-assets-is-file": (lambda w: _make_file(w.wiki / "assets"),
                            lambda w: ["place", str(w.new_checkin), "--wiki", str(w.wiki)]),
}


@pytest.mark.parametrize("case", list(NOT_A_FOLDER))
def test_output_path_of_the_wrong_kind(world: World, case: str, capsys) -> None:
    """ENOTDIR / EISDIR / EEXIST where a stage writes: one clear line, nothing else changed."""
    make, argv = NOT_A_FOLDER[case]
    make(world)
    before = faultkit.snapshot(world.root)
    listed = faultkit.listing(world.root)
    cli_error(argv(world), capsys)
    assert faultkit.snapshot(world.root) == before
    new_paths = sorted(p for p in faultkit.listing(world.root) - listed if not p.endswith(".lock"))
    assert new_paths == [], f"{case}: left {new_paths}"


def _fsize_limit(limit: int):
    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return preexec


@pytest.mark.parametrize("limit", [4_000, 60_000, pytest.param(150_000, marks=pytest.mark.heavy)])
@pytest.mark.parametrize("stage", list(STAGE_ARGV))
def test_file_size_limit_keeps_previous_outputs(world: World, stage: str, limit: int) -> None:
    """Under RLIMIT_FSIZE (as prlimit --fsize) writes past the limit fail with EFBIG in every
    process of the stage (latexmk and pdflatex too): one line, previous outputs intact."""
    before = faultkit.snapshot(world.root)
    out = faultkit.run(STAGE_ARGV[stage](world), cwd=world.root, preexec_fn=_fsize_limit(limit))
    after = faultkit.snapshot(world.root)
    if out.rc == 0:  # every file of this stage fitted under the limit: then it must be complete
        assert limit > 4_000, f"{stage}: nothing it writes is below 4 kB, yet it succeeded"
        assert faultkit.incomplete_files(after) == []
        return
    lines = out.stderr.strip().splitlines()
    command = STAGE_ARGV[stage](world)[0]
    if out.rc == 1:  # only a report whose .tex was written but whose PDF did not compile: done, but failing
        assert command == "report" and lines and lines[-1].startswith("checkin report: ") \
            and "PDF compile failed" in lines[-1], out.stderr
    else:
        assert out.rc == 2 and lines and lines[-1].startswith(f"checkin {command}: error: "), out.stderr
    assert "Traceback" not in out.stderr
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    allowed = {k for k in changed if k.endswith(("report.log", "report.failed.tex"))}  # kept on purpose
    assert set(changed) - allowed == set(), f"{stage} under fsize {limit}: changed {changed}"


# --- two of a stage at once ------------------------------------------------------------------

def _start(w: World, args: list[str]):
    return faultkit.popen(args, cwd=w.root)


def _finish(p) -> faultkit.Outcome:
    out, err = p.communicate(timeout=300)
    return faultkit.Outcome(p.returncode, out, err, 0.0)


def test_file_lock_times_out_with_a_clear_error(tmp_path: Path) -> None:
    from analysis.fsutil import OutputError, file_lock

    lock = tmp_path / ".checkin.lock"
    with file_lock(lock):
        with pytest.raises(OutputError, match=r"\.checkin\.lock: another check-in holds this lock; gave up after 0 s"):
            with file_lock(lock, timeout_s=0.2):
                pass
    with file_lock(lock, timeout_s=0.2):  # released: taken at once
        pass


@pytest.mark.parametrize("dated", [pytest.param(True, marks=pytest.mark.heavy), False], ids=["day-lock", "out-lock"])
def test_a_held_lock_makes_the_checkin_wait(world: World, dated: bool) -> None:
    """While another holder has the day's lock (or the --out folder's), a check-in writes nothing."""
    from analysis.fsutil import file_lock

    run_dir = world.checkin.parent
    if dated:
        args = ["run", str(world.template), "--logs", str(world.logs_full), "--cache", str(world.cache),
                "--jobs", "1", "--date", "2026-12-14"]
        lock = world.day / ".checkin.lock"
    else:
        args = world.checkin_args()
        lock = run_dir / f".{world.checkin.name}.lock"
    before = faultkit.snapshot(world.root)
    listed = faultkit.listing(world.root)
    with file_lock(lock):
        p = _start(world, args)
        try:
            p.wait(timeout=3.0)  # a warm check-in takes ~2 s; it must still be waiting
            pytest.fail(f"the check-in finished while the lock was held: {p.communicate()}")
        except subprocess.TimeoutExpired:
            pass
        assert faultkit.snapshot(world.root) == before
        assert {x for x in faultkit.listing(world.root) - listed if not x.endswith(".lock")} == set()
    out = _finish(p)
    assert out.rc == 0, out.stderr
    made = sorted(run_dir.glob("checkin_*")) if dated else [world.checkin]
    assert all(load_checkin(m) for m in made)


def test_two_checkins_into_one_folder_at_once(world: World) -> None:
    """Old and new night into the same --out at once: the folder is one of them, whole."""
    p1 = _start(world, world.checkin_args(logs=world.logs_old))
    p2 = _start(world, world.checkin_args(logs=world.logs_full))
    o1, o2 = _finish(p1), _finish(p2)
    assert (o1.rc, o2.rc) == (0, 0), o1.stderr + o2.stderr
    ck = load_checkin(world.checkin)
    assert [m.to_dict() for m in ck.metrics] in (world.old_metrics["records"], world.new_metrics["records"])
    runs = {r.run for r in ck.runs}
    assert {m.run for m in ck.manifest.logs} == runs == {m.run for m in ck.metrics}
    assert [p.name for p in world.checkin.parent.glob(".checkin_AM0100.*") if p.is_dir()] == []


def test_two_dated_checkins_of_one_day_at_once(world: World) -> None:
    args = ["run", str(world.template), "--logs", str(world.logs_full), "--cache", str(world.cache),
            "--jobs", "1", "--date", "2026-12-14"]
    before = {p.name for p in world.checkin.parent.glob("checkin_*")}
    p1, p2 = _start(world, args), _start(world, args)
    o1, o2 = _finish(p1), _finish(p2)
    assert (o1.rc, o2.rc) == (0, 0), o1.stderr + o2.stderr
    made = sorted(p for p in world.checkin.parent.glob("checkin_*") if p.name not in before)
    assert len(made) == 2  # never one folder for two check-ins, even in the same minute (checkin_X, checkin_X-2)
    for m in made:
        assert [r.to_dict() for r in load_checkin(m).metrics] == world.new_metrics["records"]
    assert [p.name for p in world.checkin.parent.iterdir() if p.is_dir() and p.name.startswith(".")] == []


def _entry_checkins(text: str) -> list[str]:
    return [line.split("(`", 1)[1].split("`)", 1)[0] for line in text.splitlines() if line.startswith("- check-in: ")]


def test_two_adjudications_at_once_do_not_interleave(world: World) -> None:
    ledger, twin = world.day / "CLAIMS.md", world.day / "claims.jsonl"
    old_md, old_jsonl = ledger.read_bytes(), twin.read_bytes()
    p1 = _start(world, ["adjudicate", str(world.checkin)])
    p2 = _start(world, ["adjudicate", str(world.new_checkin)])
    o1, o2 = _finish(p1), _finish(p2)
    assert (o1.rc, o2.rc) == (0, 0), o1.stderr + o2.stderr
    md, jsonl = ledger.read_bytes(), twin.read_bytes()
    assert md.startswith(old_md) and jsonl.startswith(old_jsonl)
    assert md.count(b"# Claims ledger") == 1
    added = _entry_checkins(md[len(old_md):].decode())
    added_jsonl = [json.loads(x)["checkin"] for x in jsonl[len(old_jsonl):].splitlines()]
    n = len(added) // 2
    assert len(added) == 2 * n and n >= 1
    assert added in ([added[0]] * n + [added[-1]] * n,) and added[0] != added[-1], f"interleaved: {added}"
    assert added_jsonl == added, "CLAIMS.md and claims.jsonl received the entries in different orders"


def test_two_placements_at_once_leave_one_of_them(world: World, world_proto) -> None:
    """Old and new check-in placed into one wiki at once: the wiki equals one order of the two."""
    place = lambda ck: ["place", str(ck), "--wiki", str(world.wiki)]  # noqa: E731
    refs = []
    for first, second in ((world.checkin, world.new_checkin), (world.new_checkin, world.checkin)):
        restore(world, world_proto[1])
        for ck in (first, second):
            assert world.cli(*place(ck)).rc == 0
        refs.append(faultkit.snapshot(world.wiki))
    assert refs[0] != refs[1]
    restore(world, world_proto[1])
    p1, p2 = _start(world, place(world.checkin)), _start(world, place(world.new_checkin))
    o1, o2 = _finish(p1), _finish(p2)
    assert (o1.rc, o2.rc) == (0, 0), o1.stderr + o2.stderr
    assert faultkit.snapshot(world.wiki) in refs


def test_a_compile_that_cannot_write_its_pdf_says_why(world: World) -> None:
    """Under a 200 kB file-size limit everything of the report fits but the PDF: the one error
    line quotes pdflatex's reason, and report.tex and report.pdf stay the old pair."""
    (rep_dir,) = world.checkin.parent.glob("reports/run_*")
    old = {n: (rep_dir / n).read_bytes() for n in ("report.tex", "report.pdf")}
    assert len(old["report.pdf"]) > 200_000 > max(p.stat().st_size for p in rep_dir.glob("fig*.pdf"))
    out = faultkit.run(["report", str(world.checkin)], cwd=world.root, preexec_fn=_fsize_limit(200_000))
    line = out.stderr.strip().splitlines()[-1]
    assert out.rc == 1 and "PDF compile failed" in line, out.stderr  # done, but failing (as the nightly)
    assert "File too large" in line or "killed by SIGXFSZ" in line, line
    assert {n: (rep_dir / n).read_bytes() for n in old} == old


def test_each_stage_clears_what_a_killed_run_of_it_left(world: World) -> None:
    """Staging folders, compile folders and temp files as a SIGKILL leaves them: the next run of
    the same stage (holding the lock every writer of those files takes) removes them."""
    (rep_dir,) = world.checkin.parent.glob("reports/run_*")
    planted = {
        "checkin": [world.checkin.parent / ".checkin_AM0100.k1ll3d", world.checkin.parent / ".checkin_AM0100.old-999"],
        "report": [rep_dir / ".compile-k1ll3d", rep_dir / ".report.tex.k1ll3d.tmp", rep_dir / ".report.pdf.x.tmp"],
        "adjudicate": [world.day / ".CLAIMS.md.k1ll3d.tmp", world.day / ".claims.jsonl.k1ll3d.tmp",
                       world.new_checkin / ".verdicts.json.k1ll3d.tmp"],
        "place": [world.wiki / ".onset_footgun.md.k1ll3d.tmp",
                  world.wiki / "assets" / ".demo_inspection--s_min_J.png.k1ll3d.tmp"],
    }
    for paths in planted.values():
        for p in paths:
            if p.suffix == ".tmp":
                p.write_bytes(b"half a file")
            else:
                (p / "figures").mkdir(parents=True)
                (p / "figures" / "x.png").write_bytes(b"half a figure")
    assert len(faultkit.hidden_leftovers(world.root)) >= sum(map(len, planted.values()))
    for stage in ("report", "adjudicate", "place", "checkin"):  # a new check-in moves the report slot: last
        out = world.cli(*STAGE_ARGV[stage](world))
        assert out.rc == 0, out.stderr
        left = [p for p in planted[stage] if p.exists()]
        assert left == [], f"{stage} left {left}"
    assert faultkit.hidden_leftovers(world.root) == []


def test_two_reports_of_one_checkin_at_once(world: World) -> None:
    """The report folder's lock serializes them: both succeed, the .tex and the PDF are whole,
    nothing of either compile is left behind."""
    (rep_dir,) = world.checkin.parent.glob("reports/run_*")
    p1, p2 = _start(world, ["report", str(world.checkin)]), _start(world, ["report", str(world.checkin)])
    o1, o2 = _finish(p1), _finish(p2)
    assert (o1.rc, o2.rc) == (0, 0), o1.stderr + o2.stderr
    assert faultkit.pdf_complete((rep_dir / "report.pdf").read_bytes())
    assert (rep_dir / "report.tex").read_text().rstrip().endswith("\\end{document}")
    assert faultkit.hidden_leftovers(world.root) == []


def test_leftovers_are_not_mistaken_for_outputs(world: World) -> None:
    """A killed check-in's staging folder (holding a newer, complete-looking manifest), temp
    files beside wiki pages and assets: the wiki check, which looks for the newest check-in of
    the experiment itself, still reads only the real folders and reports nothing."""
    # the old night's check-in is the newest finished one, and the wiki is placed from it
    assert world.cli("wiki-check", "--wiki", str(world.wiki)).rc == 0
    staging = world.new_checkin.parent / ".checkin_AM0300.k1ll3d"
    shutil.copytree(world.checkin, staging)
    manifest = json.loads((staging / "manifest.json").read_text())
    (staging / "manifest.json").write_text(json.dumps({**manifest, "finished": "2099-01-01T00:00:00+00:00"}))
    (world.wiki / "assets" / ".demo_inspection--s_min_J.png.k1ll3d.tmp").write_bytes(b"\x89PNG half")
    (world.wiki / ".witnesses.md.k1ll3d.tmp").write_text("<!-- evidence:begin id=half -->\n")
    out = world.cli("wiki-check", "--wiki", str(world.wiki))
    assert out.rc == 0 and "OK" in out.stdout, out.stdout + out.stderr
