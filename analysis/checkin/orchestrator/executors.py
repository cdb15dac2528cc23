"""Where the per-run work runs: in this process, a local process pool, or a dask cluster.

A small registry (:data:`EXECUTORS`) of executors with one retry policy for all of them: a run
whose worker died (killed by the system, out of memory, a crash in native code) is tried once
more (:data:`MAX_ATTEMPTS` in all); if its worker dies again it is checked in as ``failed``
alone, with the reason, and the check-in goes on. A run can only be blamed when it is known to
be the one that killed its worker, so after a local pool breaks, the runs it had not finished
are retried one per fresh process. In this process there is nothing to isolate a run from: a
run that kills the process ends the check-in (use a pool or dask for untrusted logs).

Workers get absolute paths (a dask worker's working folder is not ours); results come back
under the path this process knows.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from concurrent.futures.thread import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

from analysis.checkin.runwork import RunResult, failed_result
from analysis.errors import CheckinError
from analysis.fsutil import fs_text
from analysis.schema.template import Template

#: Tries of a run whose worker died, the first included.
MAX_ATTEMPTS = 2


class ExecutorError(CheckinError):
    """The work cannot be run at all (a scheduler that does not answer or is lost)."""


@dataclass(frozen=True)
class Job:
    """One run to check in: its log as this process names it, and the log's sha256."""

    log: str
    sha256: str | None


#: (absolute log path, sha256) -> result: the per-run work with the template, cache and
#: decoder bound (``functools.partial(process_run, ...)``), picklable for workers.
Task = Callable[[str, "str | None"], RunResult]


class Progress(Protocol):
    def update(self, n: int) -> object: ...


class Executor(Protocol):
    """Runs every job, yielding results as they finish (any order)."""

    def __call__(self, jobs: Sequence[Job], task: Task, template: Template, progress: Progress) -> Iterator[RunResult]: ...


def _died(job: Job, template: Template, why: str) -> RunResult:
    return failed_result(job.log, template, f"its worker died in each of {MAX_ATTEMPTS} tries ({why}); "
                         "the log may crash or exhaust a worker", job.sha256)


def _here(job: Job, result: RunResult) -> RunResult:
    """The result under the path this process gave the job (workers got it absolute), as text
    (:func:`analysis.fsutil.fs_text`: what the result names it by)."""
    log = fs_text(job.log)
    return result.moved_to(log) if result.run.log != log else result


# --- in this process -----------------------------------------------------------------

def in_process(jobs: Sequence[Job], task: Task, template: Template, progress: Progress) -> Iterator[RunResult]:
    """One run after the other in this process (``--jobs 1``, or a single run)."""
    for job in jobs:
        yield _here(job, task(os.path.abspath(job.log), job.sha256))
        progress.update(1)


# --- a local process pool ------------------------------------------------------------

def local_pool(jobs: Sequence[Job], task: Task, template: Template, progress: Progress, *,
               workers: int = 2) -> Iterator[RunResult]:
    """The runs over ``workers`` local processes; after a worker died, the runs not finished are
    tried again one per fresh process (``workers`` at a time), so the one that kills its worker
    is found and failed alone."""
    pending = list(jobs)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures: dict[Future[RunResult], Job] = {
            pool.submit(task, os.path.abspath(j.log), j.sha256): j for j in pending}
        try:
            for fut in as_completed(futures):
                job = futures[fut]
                result = fut.result()
                pending.remove(job)
                yield _here(job, result)
                progress.update(1)
        except BrokenProcessPool:
            pass  # every unfinished future fails with the pool; retried below, one per process
    if pending:
        print(f"checkin: a worker process died (killed by the system: out of memory?); trying the "
              f"{len(pending)} unfinished run(s) again, each in a process of its own", file=sys.stderr)
        yield from _isolated(pending, task, template, progress, workers)


def _one_process(job: Job, task: Task, template: Template) -> RunResult:
    """The second try of a run the broken pool did not finish, alone in a fresh process (so a
    death now is this run's own)."""
    with ProcessPoolExecutor(max_workers=1) as pool:
        try:
            return _here(job, pool.submit(task, os.path.abspath(job.log), job.sha256).result())
        except BrokenProcessPool:
            return _died(job, template, "a local worker process ended without a result")


def _isolated(jobs: Sequence[Job], task: Task, template: Template, progress: Progress,
              workers: int) -> Iterator[RunResult]:
    with ThreadPoolExecutor(max_workers=workers) as threads:
        futures = [threads.submit(_one_process, job, task, template) for job in jobs]
        for fut in as_completed(futures):
            yield fut.result()
            progress.update(1)


# --- a dask.distributed cluster ------------------------------------------------------

def dask_cluster(jobs: Sequence[Job], task: Task, template: Template, progress: Progress, *,
                 scheduler: str) -> Iterator[RunResult]:
    """The runs on the dask.distributed cluster at ``scheduler``.

    dask retries a task whose workers died up to its own ``allowed-failures``, then raises
    ``KilledWorker``; such a run is submitted once more (it may only have been queued on a
    worker another run killed), and failed alone if it dies again. A lost scheduler is one
    :class:`ExecutorError` line.
    """
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
        from distributed.scheduler import KilledWorker
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as err:
        raise ExecutorError(f"--scheduler {scheduler}: cannot reach the dask scheduler ({err})") from err
    # a lost scheduler is reported below in one line; the client's own reconnect attempts
    # would log tracebacks (ERROR) on the way
    quiet = logging.getLogger("distributed.client")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        futures = client.map(task, [os.path.abspath(j.log) for j in jobs], [j.sha256 for j in jobs], pure=False)
        where = {fut.key: job for fut, job in zip(futures, jobs, strict=True)}
        tries = {job.log: 1 for job in jobs}
        pending = dask_completed(futures)
        for fut in pending:
            job = where[fut.key]
            try:
                result = _here(job, fut.result())
            except KilledWorker as err:
                if tries[job.log] < MAX_ATTEMPTS:
                    tries[job.log] += 1
                    again = client.submit(task, os.path.abspath(job.log), job.sha256, pure=False)
                    where[again.key] = job
                    pending.add(again)
                    continue
                result = _died(job, template, f"KilledWorker: {' '.join(str(err).split())}")
            except (OSError, TimeoutError, CancelledError) as err:  # FutureCancelledError: connection lost
                why = " ".join(str(err).split())
                raise ExecutorError(f"--scheduler {scheduler}: lost the dask cluster during the check-in "
                                    f"({type(err).__name__}: {why})") from err
            yield result
            progress.update(1)
    finally:
        with contextlib.suppress(Exception):
            client.close()
        quiet.setLevel(level)


#: name -> executor; :func:`choose` picks one from the command line's options
EXECUTORS: dict[str, Callable[..., Iterator[RunResult]]] = {
    "process": in_process,
    "pool": local_pool,
    "dask": dask_cluster,
}


def choose(n_runs: int, jobs: int, scheduler: str | None) -> tuple[str, dict[str, object]]:
    """The executor for ``n_runs`` runs and its options: dask when a scheduler is named, this
    process for one worker or one run, else a local pool of ``jobs`` processes."""
    if scheduler:
        return "dask", {"scheduler": scheduler}
    if jobs <= 1 or n_runs <= 1:
        return "process", {}
    return "pool", {"workers": jobs}
