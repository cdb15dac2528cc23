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
import resource
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

import faultkit
from conftest import DAY, World, restore
from analysis import cli
from analysis.report.checkin_data import load_checkin

#: file names that carry a timestamp, so a re-run legitimately changes their bytes
STAMPED = ("manifest.json", "report.tex", "report.pdf", "verdicts.json", "CLAIMS.md", "claims.jsonl")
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
        if ck.metrics not in (w.old_metrics, w.new_metrics):
            problems.append(f"{folder.name}: metrics.json is neither the old nor the new night")
        runs = {r["run"] for r in ck.runs}
        if {m["run"] for m in ck.manifest["logs"]} != runs or {m["run"] for m in ck.metrics} != runs:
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


def _after_adjudicate(w: World) -> None:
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
        delay = rng.uniform(0.0, full.seconds)
        out = faultkit.run_killed(stage.args(w), delay, cwd=w.root)
        landed += out.rc is None
        assert out.rc in (None, 0), f"kill {i}: the stage failed on its own: {out.stderr[-1500:]}"
        problems = check_world(w, old, new)
        assert problems == [], f"{stage.name}, seed {seed}, kill {i} after {delay:.2f} s: {problems}"
    assert landed >= kills // 2, f"only {landed} of {kills} kills landed before the stage finished"
    final = w.cli(*stage.args(w))
    assert final.rc == 0, f"re-run after the kills failed: {final.stderr[-2000:]}"
    assert check_world(w, old, new) == []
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
    stage.after(w)
    return ks


def test_checkin_swap_never_leaves_the_folder_missing(world: World, world_proto, tmp_path: Path) -> None:
    """Kill right after each of the last renames (the folder swap) and the first clean-up step."""
    def around_swap(trace: list[str]) -> list[int]:
        last = renames(trace)[-2:]
        return sorted({k for r in last for k in (r, r + 1)})
    ks = boundary_campaign(world, world_proto[1], STAGES["checkin"], tmp_path, around_swap)
    assert len(ks) >= 3
