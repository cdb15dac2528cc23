"""Simulate a pick-and-place campaign: one MCAP per run, the folder swapped in whole.

:func:`simulate_campaign` is the entry (like :func:`analysis.demo.campaign.simulate_campaign`
for the space robot): every run is simulated and written atomically (temp file + rename) into
a staging folder beside ``out_dir``, and when all are there the staging folder replaces
``out_dir`` in one step (:func:`analysis.fsutil.replace_dir`): a reader sees the previous
complete campaign or the new one, never a mix. Runs fan out over local processes (``jobs``).
Files are ``<variant>.mcap``, or ``<variant>_s<seed>.mcap`` with several seeds.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from analysis.demo.pickplace.config import Campaign, CampaignError, RunSpec, load_campaign
from analysis.fsutil import OutputError, replace_dir
from analysis.robot import RobotConfig, shared_model


def run_one(config: RobotConfig, gripper: tuple[str, ...], spec: RunSpec, path: str | Path) -> Path:
    """Simulate one run and write its MCAP to ``path`` (atomically)."""
    from analysis.demo.pickplace.mcapio import write_run
    from analysis.demo.pickplace.simulate import simulate_run

    result = simulate_run(shared_model(config), spec.params, spec.seed, gripper)
    return write_run(result, spec, path, urdf=config.urdf.name)


def plan(campaign: Campaign, *, seeds: int | None = None, variants: list[str] | None = None,
         first_seed: int = 0) -> list[tuple[RunSpec, str]]:
    """The runs and the file name each one gets (nothing is simulated).

    Raises:
        CampaignError: an unknown variant or a bad seed count.
    """
    specs = campaign.runs(seeds=seeds, variants=variants, first_seed=first_seed)
    several = (seeds if seeds is not None else campaign.seeds) > 1 or first_seed != 0
    return [(spec, f"{spec.stem(several)}.mcap") for spec in specs]


def _check_out_dir(out: Path) -> None:
    """``out`` may be replaced whole only if it holds nothing but logs a campaign wrote."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise OutputError(f"{out}: exists and is not a folder")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if not (p.suffix == ".mcap" and p.is_file()))
        if foreign:
            raise OutputError(f"{out}: holds {len(foreign)} entries that are not campaign logs (e.g. {foreign[0]!r}); "
                              "the simulator replaces the whole folder: give an empty folder or one of its own")


def simulate_campaign(campaign: str | Path, out_dir: str | Path, *, seeds: int | None = None,
                      variants: list[str] | None = None, jobs: int | None = None, first_seed: int = 0) -> list[Path]:
    """Simulate every run of ``campaign`` into ``out_dir``, which is replaced whole.

    Args:
        campaign: the campaign YAML (``analysis_YAMLs/campaigns/pickplace.yaml``).
        out_dir: the folder for the logs; it must not exist, or hold only ``.mcap`` files.
        seeds: seeds per variant (seed values 0..N-1); default the campaign's.
        variants: only these variants; default all, in campaign order.
        jobs: worker processes; default the machine's cores; 1 runs in this process.
        first_seed: the first seed value (seeds first_seed..first_seed+N-1).

    Returns:
        The written MCAP paths (in ``out_dir``), in campaign order.

    Raises:
        CampaignError: the campaign is invalid or names an unknown variant; ``jobs`` < 1.
        OutputError: ``out_dir`` holds other files, or cannot be written (the previous
            folder is then kept as it was).
    """
    camp = load_campaign(campaign)
    runs = plan(camp, seeds=seeds, variants=variants, first_seed=first_seed)
    n_jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if n_jobs < 1:
        raise CampaignError(f"{campaign}: jobs must be at least 1, got {n_jobs}")
    out = Path(out_dir)
    _check_out_dir(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    except OSError as err:
        raise OutputError(f"{out}: cannot write here: {err.strerror or err}") from err
    try:
        targets = [staging / name for _, name in runs]
        if min(n_jobs, len(runs)) == 1:
            for (spec, _), path in zip(runs, targets, strict=True):
                run_one(camp.robot, camp.gripper, spec, path)
        else:
            with ProcessPoolExecutor(max_workers=min(n_jobs, len(runs))) as pool:
                futures = [pool.submit(run_one, camp.robot, camp.gripper, spec, path)
                           for (spec, _), path in zip(runs, targets, strict=True)]
                for fut in futures:
                    fut.result()
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700; the logs are ordinary output
        replace_dir(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [out / name for _, name in runs]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m analysis.demo.pickplace CAMPAIGN --out DIR [--seeds N] [--variants ...] [--jobs N]``."""
    ap = argparse.ArgumentParser(prog="python -m analysis.demo.pickplace", description=__doc__.splitlines()[0])
    ap.add_argument("campaign")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--variants", nargs="+")
    ap.add_argument("--jobs", type=int)
    args = ap.parse_args(argv)
    try:
        paths = simulate_campaign(args.campaign, args.out, seeds=args.seeds, variants=args.variants, jobs=args.jobs)
    except (CampaignError, OutputError) as err:
        print(f"{ap.prog}: error: {err}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0
