"""``checkin simulate``: fly every run of a campaign and write one MCAP per run.

:func:`simulate_campaign` is the public entry (the Orchestrator calls it on a fresh clone);
:func:`main` is the CLI handler. The runs are cut into lockstep batches (:func:`tasks`), one
per local process (``jobs``, default the machine's cores), each process keeping one
:class:`~analysis.robot.RobotModel`; a tqdm bar on stderr counts finished runs. Files are
``DIR/<variant>.mcap``, or ``DIR/<variant>_s<seed>.mcap`` when a variant has several seeds;
the whole folder is generated beside ``DIR`` and swapped in at once, so a killed simulation
never leaves a partial campaign in ``DIR``.
"""
from __future__ import annotations

import argparse
import glob
import os
import shutil
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from analysis.demo.config import CampaignError, RunSpec, load_campaign
from analysis.errors import CheckinError
from analysis.fsutil import DIR_MODE, OutputError, file_lock, replace_dir
from analysis.provenance import REPO_ROOT, git_commit

if TYPE_CHECKING:
    from analysis.robot import RobotModel

#: The demo campaign shipped with the repository.
DEFAULT_CAMPAIGN = REPO_ROOT / "analysis_YAMLs" / "campaigns" / "demo.yaml"


def _robot() -> RobotModel:
    """One robot model per process (cheap, but its data buffer is reused across runs)."""
    from analysis.demo.robot import BREVE
    from analysis.robot import shared_model

    return shared_model(BREVE)


def run_one(spec: RunSpec, path: str | Path) -> Path:
    """Simulate one run and write its MCAP to ``path``.

    Raises:
        CheckinError: bad parameters (mission, controller, plant) or an unwritable path.
    """
    return run_batch([(spec, Path(path))])[0]


def run_batch(runs: list[tuple[RunSpec, Path]]) -> list[Path]:
    """Simulate runs in lockstep (:func:`analysis.demo.simulate.simulate_runs`) and write each
    one's MCAP to its path (atomically). One task of a worker process.

    Raises:
        CheckinError: bad parameters (mission, controller, plant) or an unwritable path.
    """
    from analysis.demo.mcapio import write_run
    from analysis.demo.simulate import simulate_runs

    results = simulate_runs([(spec.params, spec.seed) for spec, _ in runs], robot=_robot())
    return [write_run(result, spec, path) for result, (spec, path) in zip(results, runs, strict=True)]


def check_run(path: Path, spec: RunSpec) -> None:
    """Build the run's mission, controller and plant once, so that a parameter out of range
    fails here, naming the campaign and the variant, before any process starts.

    Raises:
        CampaignError: the mission, controller or plant rejects the variant's parameters.
    """
    import numpy as np

    from analysis.demo.controller import Controller
    from analysis.demo.mission import Mission
    from analysis.demo.plant import Plant

    try:
        mission = Mission.from_params(spec.params)
        Controller(_robot(), mission, spec.params)
        Plant(_robot(), spec.params, mission.dt, np.random.default_rng(0))
    except CheckinError as err:
        raise CampaignError(f"{path}: variant '{spec.variant}': {err}") from None


def plan(campaign: str | Path, out_dir: str | Path, *, duration: float | None = None, rate: float | None = None,
         seeds: int | None = None, variants: list[str] | None = None, first_seed: int = 0) -> list[tuple[RunSpec, Path]]:
    """The runs of a campaign and the file each one goes to (nothing is simulated).

    Raises:
        CampaignError: see :func:`analysis.demo.config.load_campaign` and ``Campaign.runs``.
    """
    camp = load_campaign(campaign)
    specs = camp.runs(seeds=seeds, variants=variants, duration=duration, rate=rate, first_seed=first_seed)
    for spec in specs:
        check_run(camp.path, spec)
    several = (seeds if seeds is not None else camp.seeds) > 1 or first_seed != 0
    out = Path(out_dir)
    return [(spec, out / f"{spec.stem(several)}.mcap") for spec in specs]


def tasks(runs: list[tuple[RunSpec, Path]], jobs: int) -> list[list[tuple[RunSpec, Path]]]:
    """Cut the runs into lockstep batches for ``jobs`` processes: ``jobs`` batches of equal size
    (at most :data:`~analysis.demo.simulate.LOCKSTEP_MAX_RUNS` runs each), in campaign order."""
    from analysis.demo.simulate import LOCKSTEP_MAX_RUNS

    size = max(1, min(LOCKSTEP_MAX_RUNS, -(-len(runs) // max(jobs, 1))))
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def simulate_campaign(campaign: str | Path, out_dir: str | Path, *, duration: float | None = None,
                      rate: float | None = None, seeds: int | None = None, variants: list[str] | None = None,
                      jobs: int | None = None, progress: bool = True, first_seed: int = 0) -> list[Path]:
    """Simulate every run of ``campaign`` into ``out_dir``, which appears whole or not at all.

    The logs are written into a hidden staging folder beside ``out_dir``
    (``.<name>.staging-XXXX``), which is then swapped in as one step
    (:func:`analysis.fsutil.replace_dir`): a simulation killed at any instant leaves ``out_dir``
    as it was (missing, or the previous complete campaign), never a partial campaign that a
    later check-in would take for the whole. Files already in ``out_dir`` that this campaign
    does not write are kept (hard-linked into the new folder just before the swap). One
    generation of a folder at a time (a lock beside it, ``.<name>.lock``); what a killed one
    left (staging folders) is removed by the next.

    Args:
        campaign: the campaign YAML (:data:`DEFAULT_CAMPAIGN` for the demo).
        out_dir: folder for the logs (created with its parents).
        duration, rate: override ``mission.duration`` / ``mission.rate`` of every run.
        seeds: seeds per variant (seed values 0..N-1); default the campaign's.
        variants: only these variants; default all, in campaign order.
        jobs: worker processes; default the machine's cores; 1 runs in this process.
        progress: show a tqdm bar on stderr.
        first_seed: the first seed value (seeds first_seed..first_seed+N-1).

    Returns:
        The written MCAP paths (under ``out_dir``), in campaign order.

    Raises:
        CampaignError: the campaign is invalid or names an unknown variant; ``--jobs`` < 1.
        CheckinError: a run's parameters are out of range, or ``out_dir`` is not writable or
            not a folder (``OutputError``); ``out_dir`` is then left as it was.
    """
    runs = plan(campaign, out_dir, duration=duration, rate=rate, seeds=seeds, variants=variants, first_seed=first_seed)
    n_jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if n_jobs < 1:
        raise CampaignError(f"{campaign}: --jobs must be at least 1, got {n_jobs}")
    target = _target(Path(out_dir))
    with file_lock(target.parent / f".{target.name}.lock"):
        clear_stale_staging(target)
        staging = _staging(target)
        try:
            staged = [(spec, staging / path.name) for spec, path in runs]
            _simulate(staged, min(n_jobs, len(runs)), progress)
            _keep_others(target, staging, {path.name for _, path in runs})
            replace_dir(staging, target)
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)
    return [path for _, path in runs]


def _simulate(runs: list[tuple[RunSpec, Path]], n_jobs: int, progress: bool) -> None:
    bar = tqdm(total=len(runs), unit="run", desc="simulate", disable=not progress, file=sys.stderr)
    try:
        batches = tasks(runs, n_jobs)
        if n_jobs == 1 or len(batches) == 1:
            for batch in batches:
                run_batch(batch)
                bar.update(len(batch))
        else:
            git_commit()  # every log's metadata names it: look it up once, before the workers fork
            with ProcessPoolExecutor(max_workers=min(n_jobs, len(batches))) as pool:
                futures = {pool.submit(run_batch, batch): len(batch) for batch in batches}
                for fut in as_completed(futures):
                    fut.result()
                    bar.update(futures[fut])
    finally:
        bar.close()


def _target(out: Path) -> Path:
    """The folder to swap (symlinks resolved, so a linked ``out_dir`` keeps its link).

    Raises:
        OutputError: ``out_dir`` is a file, or its parent cannot be created.
    """
    target = out.resolve()
    if target.exists() and not target.is_dir():
        raise OutputError(f"{out}: exists and is not a folder; the campaign's logs need a folder there")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"{out}: cannot create its parent folder: {err.strerror or err}") from err
    return target


def _staging(target: Path) -> Path:
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.staging-", dir=target.parent))
        staging.chmod(DIR_MODE)  # mkdtemp makes it private; the logs folder is an ordinary one
    except OSError as err:
        raise OutputError(f"{target}: cannot write the campaign beside it: {err.strerror or err}") from err
    return staging


def clear_stale_staging(target: Path) -> list[Path]:
    """Remove the staging folders (and folders swapped out by a fallback rename) that a killed
    generation of ``target`` left beside it. Only call it holding ``target``'s lock."""
    removed = []
    for pattern in (f".{glob.escape(target.name)}.staging-*", f".{glob.escape(target.name)}.old-*"):
        for p in target.parent.glob(pattern):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
                removed.append(p)
    return removed


def _keep_others(target: Path, staging: Path, written: set[str]) -> None:
    """Hard-link what ``target`` holds besides this campaign's logs into ``staging``, so the
    swap keeps it (a copy where links cannot be made)."""
    if not target.is_dir():
        return
    try:
        for entry in target.iterdir():
            if entry.name in written or (entry.name.startswith(".") and entry.name.endswith(".tmp")):
                continue
            dest = staging / entry.name
            if entry.is_symlink():
                os.symlink(os.readlink(entry), dest)
            elif entry.is_dir():
                shutil.copytree(entry, dest, symlinks=True, copy_function=_link_or_copy)
            else:
                _link_or_copy(str(entry), str(dest))
    except OSError as err:
        raise OutputError(f"{target}: cannot carry its other files over into the new campaign folder: "
                          f"{err.strerror or err}; the folder is left as it was") from err


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def main(args: argparse.Namespace) -> int:
    """CLI handler of ``checkin simulate``; prints the written paths, one per line."""
    paths = simulate_campaign(args.campaign, args.out, duration=args.duration, rate=args.rate, seeds=args.seeds,
                              variants=args.variants, jobs=args.jobs, progress=True)
    for p in paths:
        print(p)
    others = sorted(set(Path(args.out).glob("*.mcap")) - {Path(p) for p in paths})
    if others:
        # not deleted (they are the user's), but a check-in over DIR would pick them up too
        print(f"checkin simulate: note: {args.out} also holds {len(others)} other log(s) this run did not write, "
              f"e.g. {others[0].name}", file=sys.stderr)
    return 0
