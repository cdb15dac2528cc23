"""The Orchestrator: template in, check-in folder out.

:func:`run_checkin` validates the template before any work, finds and fingerprints the runs
(:mod:`.logs`), reuses cached per-run results keyed by what a run reads (:mod:`.caches`), fans
the rest of the per-run work (:func:`analysis.checkin.runwork.process_run`) out over this
process, local processes or a dask.distributed cluster (:mod:`.executors`), draws the
overlays (:mod:`.overlays`), and writes the check-in folder atomically (:mod:`.outputs`) in the
layout of :mod:`analysis.contract.layout`. It does not generate logs: the command line does,
for the demo, before calling it.
"""
from __future__ import annotations

import functools
import os
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Protocol

from analysis.checkin import runwork
from analysis.checkin.orchestrator import executors
from analysis.checkin.orchestrator.caches import ResultCache, figures_cached, figures_key, result_key, run_key_base
from analysis.checkin.orchestrator.logs import LogFile, dedupe, find_logs, fingerprint_all
from analysis.checkin.orchestrator.outputs import (
    destination,
    staged,
    write_distributions,
    write_manifest,
    write_runs,
    write_tables,
)
from analysis.checkin.orchestrator.overlays import draw_overlays
from analysis.checkin.orchestrator.preflight import check_claims, check_incumbent, preflight
from analysis.checkin.recompute import check_model, config_of
from analysis.checkin.runwork import RunResult, failed_result
from analysis.contract.layout import FIRST_NIGHT, LAST_NIGHT, CheckinPaths, ingest_cache, night_in_range
from analysis.contract.records import (
    CacheUse,
    DistributionRecord,
    FileRef,
    LogEntry,
    Manifest,
    MetricInfo,
    MetricRecord,
    RunRecord,
)
from analysis.errors import CheckinError
from analysis.fsutil import atomic_write_bytes, fs_text
from analysis.project import Project, find_project
from analysis.provenance import git_commit, now_iso, sha256_file, tool_version
from analysis.schema.template import Template, load_template


class OrchestratorError(CheckinError):
    """The check-in cannot run: no logs, a bad date, an output folder that cannot be written."""


@dataclass(frozen=True)
class CheckinResult:
    """A written check-in: its folder, manifest and records, and what was said on the way."""

    checkin_dir: Path
    manifest: Manifest
    runs: tuple[RunRecord, ...]
    records: tuple[MetricRecord, ...]
    cache_hits: int
    notes: tuple[str, ...] = ()


def night(date: str | None) -> datetime:
    """The night a check-in belongs to: ``YYYY-MM-DD`` at the current local time, or now.

    Raises:
        OrchestratorError: not ``YYYY-MM-DD`` (four-digit year), or outside the nights a day
            folder can name (:data:`analysis.contract.layout.FIRST_NIGHT` .. ``LAST_NIGHT``).
    """
    now = datetime.now().astimezone()
    if not date:
        if not night_in_range(now):
            raise OrchestratorError(f"today ({now.date()}) is outside {FIRST_NIGHT}..{LAST_NIGHT}, the nights a day "
                                    "folder can name: check the clock, or pass --date")
        return now
    if not re.fullmatch(r"\d{4}-\d{2}-\d{2}", date):
        raise OrchestratorError(f"--date {date!r}: expected YYYY-MM-DD")
    try:
        day = datetime.strptime(date, "%Y-%m-%d")
    except ValueError:
        raise OrchestratorError(f"--date {date!r}: expected YYYY-MM-DD") from None
    if not night_in_range(day):
        raise OrchestratorError(f"--date {date}: outside {FIRST_NIGHT}..{LAST_NIGHT}: day folders name a night "
                                "logs_<Mon><DD>_<YY> (a two-digit year), one night only within this century")
    return now.replace(year=day.year, month=day.month, day=day.day)


class _Bar(Protocol):
    def update(self, n: int) -> object: ...

    def close(self) -> None: ...


class _NoBar:
    def update(self, n: int) -> None: ...

    def close(self) -> None: ...


def _bar(total: int, progress: bool) -> _Bar:
    """A progress bar on stderr, only when asked and stderr is a terminal."""
    if not (progress and total and sys.stderr.isatty()):
        return _NoBar()
    from tqdm import tqdm

    bar: _Bar = tqdm(total=total, desc="check-in", unit="run", file=sys.stderr, leave=False)
    return bar


def _dedupe_run_ids(results: list[RunResult]) -> list[RunResult]:
    """Two logs claiming one run id: the later one is ``<id>~<file stem>``."""
    seen: set[str] = set()
    out = []
    for r in results:
        if r.run.run in seen:
            r = r.renamed(f"{r.run.run}~{Path(r.run.log).stem}")
        seen.add(r.run.run)
        out.append(r)
    return out


def _compute(todo: Sequence[LogFile], template: Template, cache: Path | None, *, jobs: int, scheduler: str | None,
             progress: bool, decoder: str) -> Iterator[RunResult]:
    """The per-run work of ``todo`` on the chosen executor (see :mod:`.executors`)."""
    task = functools.partial(runwork.process_run, template_path=os.path.abspath(template.path),
                             cache_dir=str(ingest_cache(cache).absolute()) if cache else None, decoder=decoder)
    name, options = executors.choose(len(todo), jobs, scheduler)
    bar = _bar(len(todo), progress)
    try:
        work = [executors.Job(str(f.path), f.sha256) for f in todo]
        yield from executors.EXECUTORS[name](work, task, template, bar, **options)
    finally:
        bar.close()


def run_checkin(
    template_path: str | Path,
    *,
    logs: str | Path | None = None,
    out: str | Path | None = None,
    jobs: int | None = None,
    scheduler: str | None = None,
    cache_dir: str | Path | None | bool = None,
    date: str | None = None,
    progress: bool = True,
    decoder: str = "native",
    allow_partial: bool = False,
    project: Project | None = None,
    claims: bool = False,
    finish: Callable[[Path], object] | None = None,
) -> CheckinResult:
    """Run a check-in template over a mission's logs; see the module docstring.

    Args:
        template_path: the template.
        logs: a folder or glob of MCAP logs overriding the template's ``runs.path``.
        out: the check-in folder (default: the dated layout under the template's output root).
        jobs: local worker processes (default: cores).
        scheduler: a dask.distributed scheduler address; when given, runs go there.
        cache_dir: the cache folder (default the project's ``.checkin/cache``); ``False``
            disables caching.
        date: ``YYYY-MM-DD`` of the night (default today).
        progress: a progress bar on stderr when it is a terminal.
        decoder: ``native`` or ``mcap-ros2`` (the reference decoder, for benchmarks).
        allow_partial: record that a check-in with problems (a failed run, an empty window) was
            let through; it is written either way, with its problems in the manifest.
        project: where the template's relative paths point (default: :func:`find_project`).
        claims: the claims will be adjudicated (the nightly): the variants and regime values
            they name are checked against the runs' metadata before any work.
        finish: called with the staging folder once every file of the check-in is in it, before
            it is swapped in: what it writes there (the command line's page) is part of the
            check-in, swapped in with it or not at all.

    Raises:
        CheckinError: the template is invalid, no logs, the output cannot be written.
    """
    started = now_iso()
    template = load_template(template_path)
    check_model(template)  # the robot's URDF, frames and joints, before any log is opened
    project = project or find_project(template=template.path)
    when = night(date)
    where = str(logs) if logs is not None else str(project.resolve(template.runs.path))
    found = find_logs(where, template.runs.glob)
    if not found.logs:
        origin = "--logs" if logs is not None else f"{template.path}: runs.path"
        raise OrchestratorError(f"{origin} {where}: no files matching {template.runs.glob!r}")
    cache = None if cache_dir is False else project.cache if cache_dir in (None, True) else Path(str(cache_dir))
    files, duplicates = dedupe(fingerprint_all(found.logs))
    notes = tuple(fs_text(n) for n in (*found.skipped, *duplicates))
    for note in notes:
        print(f"checkin: {note}", file=sys.stderr)
    work, said = _results(files, template, cache, jobs=jobs or os.cpu_count() or 1, scheduler=scheduler,
                          progress=progress, decoder=decoder, claims=claims)
    said = tuple(fs_text(n) for n in said)
    for note in said:
        print(f"checkin: {note}", file=sys.stderr)
    notes = (*notes, *said)
    with destination(project.resolve(template.output_root), template.experiment, when, Path(out) if out else None) \
            as dest, \
            staged(dest.folder) as paths:
        manifest = _write(paths, dest.checkin_id, template, work, started=started, when=when, cache=cache,
                          allow_partial=allow_partial, project=project.root)
        if finish is not None:
            finish(paths.folder)
    return CheckinResult(dest.folder, manifest, work.runs, work.records, work.hits, notes)


@dataclass(frozen=True)
class _Work:
    """Every run's result in file order, the result-cache key of each log, and the counts."""

    results: list[RunResult]
    keys: dict[str, str]
    hits: int
    computed: int

    @property
    def runs(self) -> tuple[RunRecord, ...]:
        return tuple(r.run for r in self.results)

    @property
    def records(self) -> tuple[MetricRecord, ...]:
        return tuple(rec for r in self.results for rec in r.records)

    @property
    def distributions(self) -> tuple[DistributionRecord, ...]:
        return tuple(d for r in self.results for d in r.distributions)


def _results(files: Sequence[LogFile], template: Template, cache: Path | None, *, jobs: int, scheduler: str | None,
             progress: bool, decoder: str, claims: bool = False) -> tuple[_Work, tuple[str, ...]]:
    """Cached results of unchanged runs, the others computed (and cached) once the preflight
    passed; a log that cannot be read or is not MCAP is a failed run of its own. Returns the
    work and what the preflight says once."""
    store = ResultCache(cache)
    results: list[RunResult] = []
    keys: dict[str, str] = {}
    todo: list[LogFile] = []
    robot = None if template.witnesses is None else sha256_file(config_of(template.witnesses).urdf)
    base = run_key_base(template, decoder, robot)
    for f in files:
        if f.sha256 is None:
            results.append(failed_result(str(f.path), template, f.problem or "cannot be read"))
            continue
        keys[fs_text(f.path)] = key = result_key(f.sha256, base)  # (a result names its log as text)
        hit = store.get(key)
        if hit is None:
            todo.append(f)
        else:
            results.append(hit.moved_to(fs_text(f.path)))  # same bytes, possibly moved
    hits = len(results) - sum(1 for f in files if f.sha256 is None)
    checked = preflight(template, [f.path for f in todo], known_good=hits,  # before any work
                        cache_dir=ingest_cache(cache).absolute() if cache else None,
                        sha256={str(f.path): f.sha256 for f in todo})
    check_incumbent(template, [*(r.run.variant for r in results if r.run.status != "failed"),
                               *(i.variant for i in checked.identities.values())])
    if claims:
        check_claims(template, [*((r.run.variant, r.run.regime) for r in results if r.run.status != "failed"),
                                *((i.variant, i.regime) for i in checked.identities.values())])
    if hits:
        print(f"checkin: {hits} of {len(files)} runs unchanged since a cached check-in; reusing their results",
              file=sys.stderr)
    for res in _compute(todo, template, cache, jobs=jobs, scheduler=scheduler, progress=progress, decoder=decoder):
        store.put(keys[res.run.log], res)
        results.append(res)
    order = {fs_text(f.path): i for i, f in enumerate(files)}
    work = _Work(_dedupe_run_ids(sorted(results, key=lambda r: order[r.run.log])), keys, hits, len(todo))
    return work, checked.notes


def problems(runs: Sequence[RunRecord], records: Sequence[MetricRecord]) -> tuple[str, ...]:
    """One line per failed run and per run whose window selected nothing (its metrics on that
    window have no value): what makes a check-in partial."""
    out = [f"run {r.run} ({r.variant}) failed: {r.reasons[-1] if r.reasons else 'no reason given'}"
           for r in runs if r.status == "failed"]
    failed = {r.run for r in runs if r.status == "failed"}
    empty: dict[tuple[str, str, str | None], int] = {}
    for rec in records:
        if rec.run not in failed and rec.status.startswith(runwork.EMPTY_WINDOW):
            key = (rec.run, rec.variant, rec.window)
            empty[key] = empty.get(key, 0) + 1
    out += [f"run {run} ({variant}): window '{window}' is empty: {n} metric(s) have no value"
            for (run, variant, window), n in empty.items()]
    return tuple(out)


def _write(paths: CheckinPaths, checkin_id: str, template: Template, work: _Work, *, started: str, when: datetime,
           cache: Path | None, allow_partial: bool, project: Path) -> Manifest:
    """Every file of the check-in into the staging folder ``paths``; the manifest last."""
    figures = figures_cached(lambda folder: draw_overlays(template, work.results, folder), paths.figures_dir, cache,
                             figures_key(template, work.results, work.keys))
    runs = work.runs
    write_tables(paths, work.records, template.runs.regime_keys)
    write_runs(paths, runs)
    write_distributions(paths, work.distributions)
    atomic_write_bytes(paths.template_copy, template.path.read_bytes())
    claims_ref = None
    if template.claims_file:
        atomic_write_bytes(paths.claims_copy, template.claims_file.read_bytes())
        claims_ref = FileRef(str(template.claims_file), sha256_file(template.claims_file))
    robot = None
    if template.witnesses is not None:
        urdf = config_of(template.witnesses).urdf
        robot = FileRef(str(urdf), sha256_file(urdf))
    manifest = Manifest(
        checkin_id=checkin_id, experiment=template.experiment, title=template.title, robot=robot,
        incumbent=template.runs.incumbent, regime_keys=template.runs.regime_keys,
        template=FileRef(str(template.path), template.sha256), claims_file=claims_ref,
        logs=tuple(LogEntry(r.log, r.sha256, r.run, r.variant, r.status) for r in runs),
        figures=tuple(figures), summary_metrics=template.summary, witness_check=template.witnesses is not None,
        date=when.strftime("%Y-%m-%d"), cache=CacheUse(work.hits, work.computed), started=started,
        finished=now_iso(), tool_version=tool_version(), git_commit=git_commit(project),
        problems=problems(runs, work.records), partial_accepted=allow_partial, description=template.description,
        metrics=tuple(MetricInfo(m.name, m.description, m.direction) for m in template.metrics.values()))
    write_manifest(paths, manifest)
    return manifest
