"""The Orchestrator: template in, check-in folder out.

It alone knows the folder layout. It validates the template before any work, finds the runs
(generating the demo campaign when a fresh clone has none), fans the per-run work
(:func:`analysis.checkin.runwork.process_run`) out over local processes or a
dask.distributed cluster, reuses cached per-run results keyed by content hash, gathers, draws
the overlays, and writes the check-in folder atomically (built beside, then renamed in):

    <root>/logs_<Mon><DD>_<YY>/<experiment>/run/checkin_<AM|PM><HHMM>/
        metrics.json  metrics.csv  metrics.parquet  runs.json  manifest.json
        template.yaml  [claims.yaml]  figures/<name>.png|pdf
"""
from __future__ import annotations

import argparse
import contextlib
import glob as globmod
import json
import logging
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from concurrent.futures import CancelledError, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from analysis.errors import CheckinError
from analysis.fsutil import (DIR_MODE, OutputError, atomic_write_bytes, atomic_write_text, confined, file_lock,
                             replace_dir)
from analysis.provenance import REPO_ROOT, now_iso, sha256_bytes, sha256_file, stamp

DEMO_TEMPLATE = REPO_ROOT / "analysis_YAMLs" / "templates" / "checkin.yaml"


class OrchestratorError(CheckinError):
    """The check-in cannot run: no logs, a bad output folder, a scheduler that does not answer."""


@dataclass
class CheckinResult:
    checkin_dir: Path
    records: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    manifest: dict[str, Any]
    cache_hits: int


# --- layout ---------------------------------------------------------------------------

def day_folder_name(when: datetime) -> str:
    """``logs_Dec14_26`` for 14 December 2026."""
    return f"logs_{when.strftime('%b')}{when.strftime('%d')}_{when.strftime('%y')}"


def clock_id(when: datetime) -> str:
    """``PM0130`` for 13:30."""
    return when.strftime("%p%I%M")


def parse_date(text: str | None) -> datetime:
    now = datetime.now().astimezone()
    if not text:
        return now
    try:
        day = datetime.strptime(text, "%Y-%m-%d")
    except ValueError:
        raise OrchestratorError(f"--date {text!r}: expected YYYY-MM-DD") from None
    return now.replace(year=day.year, month=day.month, day=day.day)


# --- runs -----------------------------------------------------------------------------

def find_logs(path: str | Path, pattern: str) -> list[Path]:
    """MCAP files of a folder (matching ``pattern``) or of a glob, sorted."""
    p = Path(path)
    if p.is_dir():
        return sorted(q for q in p.glob(pattern) if q.is_file())
    return sorted(Path(q) for q in globmod.glob(str(p)) if Path(q).is_file())


def resolve_logs(template: Any, logs_arg: str | None, *, progress: bool) -> list[Path]:
    """The logs to check in; generates the demo campaign into an empty default folder."""
    if logs_arg is not None:
        logs = find_logs(logs_arg, template.runs.glob)
        if not logs:
            raise OrchestratorError(f"--logs {logs_arg}: no files matching {template.runs.glob!r}")
        return logs
    logs = find_logs(template.runs.path, template.runs.glob)
    if logs:
        return logs
    if not template.runs.demo_campaign:
        raise OrchestratorError(f"{template.path}: runs.path {template.runs.path!r} holds no {template.runs.glob!r} logs")
    from analysis.demo.campaign import simulate_campaign

    campaign = Path(template.runs.demo_campaign)
    campaign = campaign if campaign.is_absolute() else REPO_ROOT / campaign
    out = Path(template.runs.path)
    print(f"checkin: no logs in {out}; generating the demo campaign {campaign.name} there first", file=sys.stderr)
    simulate_campaign(campaign, out, progress=progress)
    logs = find_logs(out, template.runs.glob)
    if not logs:
        raise OrchestratorError(f"{campaign}: the demo campaign wrote no logs into {out}")
    return logs


# --- result cache ---------------------------------------------------------------------

def _result_key(log_sha: str, template_sha: str) -> str:
    from analysis import __version__
    from analysis.checkin.runwork import WORK_VERSION

    return sha256_bytes(f"{log_sha}|{template_sha}|{__version__}|{WORK_VERSION}".encode())[:40]


def log_sha256(path: Path, cache: Path | None) -> str:
    """A log's full sha256 through the ingest cache's fast-key map (size, mtime, edges), so the
    workers' ``Log.sha256`` and a warm check-in do not read every log through again."""
    if cache is None:
        return sha256_file(path)
    from analysis.ingest.cache import ColumnCache

    return ColumnCache(cache).content_sha256(path)


def _cache_get(cache_dir: Path | None, key: str) -> dict[str, Any] | None:
    if cache_dir is None:
        return None
    path = cache_dir / "results" / f"{key}.json"
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) and data.get("key") == key else None
    except (OSError, ValueError):
        return None  # missing or half-written: recompute


def _cache_put(cache_dir: Path | None, key: str, result: dict[str, Any]) -> None:
    if cache_dir is None or result["run"]["status"] == "failed":
        return
    with contextlib.suppress(OutputError):
        atomic_write_text(cache_dir / "results" / f"{key}.json", json.dumps({**result, "key": key}))


# --- fan-out --------------------------------------------------------------------------

def _fan_out(paths: list[Path], template_path: Path, cache_arg: Any, *, jobs: int, scheduler: str | None,
             progress: bool, decoder: str = "native") -> Iterator[dict[str, Any]]:
    from analysis.checkin.runwork import process_run

    bar = _bar(len(paths), progress and bool(paths))
    try:
        if scheduler:
            yield from _fan_out_dask(paths, template_path, cache_arg, scheduler, bar, decoder)
        elif jobs <= 1 or len(paths) == 1:
            for p in paths:
                yield process_run(str(p), str(template_path), cache_arg, decoder)
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [pool.submit(process_run, str(p), str(template_path), cache_arg, decoder) for p in paths]
                done = 0
                try:
                    for fut in as_completed(futures):
                        yield fut.result()
                        done += 1
                        bar.update(1)
                except BrokenProcessPool as err:
                    raise OrchestratorError(
                        f"a local worker process died during the check-in (killed by the system: out of memory?); "
                        f"{done} of {len(paths)} runs had finished (cached, unless --no-cache: a rerun does only the "
                        f"rest); with --scheduler a run that kills its worker is checked in as failed instead "
                        f"(docs/cluster.md)") from err
    finally:
        bar.close()


def _fan_out_dask(paths, template_path, cache_arg, scheduler, bar, decoder) -> Iterator[dict[str, Any]]:
    """The runs on a dask.distributed cluster.

    Workers get absolute paths (their working folder is not ours); results come back under the
    path this process knows. A run whose task was on workers that died ``allowed-failures`` + 1
    times (dask's ``KilledWorker``) is submitted once more: it may only have been queued
    on a worker another run killed. If it dies again (the log crashes or exhausts a worker) it
    is returned as a failed run and the check-in goes on; a lost scheduler is a one-line
    :class:`OrchestratorError`.
    """
    from analysis.checkin.runwork import cached_template, failed_result, process_run

    try:
        from dask.distributed import Client, as_completed as dask_completed
        from distributed.scheduler import KilledWorker
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as err:
        raise OrchestratorError(f"--scheduler {scheduler}: cannot reach the dask scheduler ({err})") from err
    here = {os.path.abspath(p): str(p) for p in paths}
    # A lost scheduler is reported below in one line; the client's own reconnect attempts
    # would log tracebacks (ERROR) on the way.
    quiet = logging.getLogger("distributed.client")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        futures = client.map(process_run, list(here), template_path=os.path.abspath(template_path),
                             cache_dir=os.path.abspath(cache_arg) if cache_arg else cache_arg, decoder=decoder,
                             pure=False)
        where = {fut.key: path for fut, path in zip(futures, here)}
        retried: set[str] = set()
        pending = dask_completed(futures)
        for fut in pending:
            try:
                res = fut.result()
            except KilledWorker as err:
                path = where[fut.key]
                if path not in retried:  # maybe only queued on a worker another run killed: once more
                    retried.add(path)
                    again = client.submit(process_run, path, template_path=os.path.abspath(template_path),
                                          cache_dir=os.path.abspath(cache_arg) if cache_arg else cache_arg,
                                          decoder=decoder, pure=False)
                    where[again.key] = path
                    pending.add(again)
                    continue
                why = " ".join(str(err).split())
                res = failed_result(where[fut.key], cached_template(template_path),
                                    f"its dask task killed every worker that ran it (KilledWorker: {why}); "
                                    "the log may crash or exhaust a worker")
            except (OSError, TimeoutError, CancelledError) as err:  # FutureCancelledError: connection lost
                why = " ".join(str(err).split())
                raise OrchestratorError(f"--scheduler {scheduler}: lost the dask cluster during the check-in "
                                        f"({type(err).__name__}: {why})") from err
            res["run"]["log"] = here[res["run"]["log"]]
            yield res
            bar.update(1)
    finally:
        with contextlib.suppress(Exception):
            client.close()
        quiet.setLevel(level)


class _NoBar:
    def update(self, n: int) -> None: ...
    def close(self) -> None: ...


def _bar(total: int, progress: bool):
    if not progress:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="check-in", unit="run", file=sys.stderr, leave=False)


# --- the check-in ---------------------------------------------------------------------

def run_checkin(
    template_path: str | Path | None = None,
    *,
    logs: str | Path | None = None,
    out: str | Path | None = None,
    jobs: int | None = None,
    scheduler: str | None = None,
    cache_dir: str | Path | None | bool = None,
    date: str | None = None,
    progress: bool = True,
    decoder: str = "native",
) -> CheckinResult:
    """Run a check-in template over a mission's logs; see the module docstring.

    Args:
        template_path: the template (default: the demo check-in).
        logs: a folder or glob of MCAP logs overriding the template's ``runs.path``.
        out: the check-in folder (default: the dated layout under the template's output root).
        jobs: local worker processes (default: cores).
        scheduler: a dask.distributed scheduler address; when given, runs go there.
        cache_dir: the cache folder (default ``logs/.cache``); ``False`` disables caching.
        date: ``YYYY-MM-DD`` of the day folder (default today).
        decoder: ``native`` or ``mcap-ros2`` (the reference decoder, for benchmarks).

    Raises:
        CheckinError: the template is invalid, no logs, the output cannot be written.
    """
    from analysis.checkin.template import load_template

    started = now_iso()
    template_path = Path(template_path) if template_path else DEMO_TEMPLATE
    template = load_template(template_path)
    paths = resolve_logs(template, str(logs) if logs is not None else None, progress=progress)
    when = parse_date(date)
    if cache_dir is False:
        cache: Path | None = None
    else:
        cache = Path(cache_dir) if cache_dir else Path(template.output_root) / ".cache"
    cache_arg = str(cache) if cache else False

    # Reuse per-run results whose log and template bytes are unchanged.
    results: list[dict[str, Any]] = []
    todo: list[Path] = []
    keys: dict[str, str] = {}
    shas: dict[str, str] = {}
    for p in paths:
        shas[str(p)] = log_sha256(p, cache)
        key = _result_key(shas[str(p)], template.sha256 + decoder)
        keys[str(p)] = key
        hit = _cache_get(cache, key)
        if hit is not None:
            hit["run"]["log"] = str(p)  # same bytes, possibly moved
            results.append(_compact(hit))
        else:
            todo.append(p)
    hits = len(results)
    if hits:
        print(f"checkin: {hits} of {len(paths)} runs unchanged since a cached check-in; reusing their results", file=sys.stderr)
    for res in _fan_out(todo, template.path, cache_arg, jobs=jobs or os.cpu_count() or 1, scheduler=scheduler, progress=progress, decoder=decoder):
        _cache_put(cache, keys[res["run"]["log"]], res)
        results.append(_compact(res))
    order = {str(p): i for i, p in enumerate(paths)}
    results.sort(key=lambda r: order[r["run"]["log"]])
    _dedupe_run_ids(results)

    runs = [r["run"] for r in results]
    records = [rec for r in results for rec in r["records"]]
    experiment = template.experiment
    day_dir = Path(template.output_root) / day_folder_name(when)
    run_dir = day_dir / experiment / "run"
    checkin_id = f"checkin_{clock_id(when)}"
    final = Path(out) if out else run_dir / checkin_id
    if not out:  # the dated layout stays inside the output root, symlinks below it included
        confined(template.output_root, final, "check-in folder")

    with _output_locks(day_dir, final, dated=not out):
        _clear_stale(final)
        staging = _staging_dir(final)
        try:
            figures = _figures_cached(template, results, staging / "figures", cache, keys)
            _write_tables(staging, records)
            atomic_write_text(staging / "runs.json", json.dumps(runs, indent=1, default=_json_default))
            atomic_write_bytes(staging / "template.yaml", template.path.read_bytes())
            claims_entry = None
            if template.claims_file:
                atomic_write_bytes(staging / "claims.yaml", Path(template.claims_file).read_bytes())
                claims_entry = {"path": str(template.claims_file), "sha256": sha256_file(template.claims_file)}
            manifest = {
                "checkin_id": checkin_id,
                "experiment": experiment,
                "title": template.title,
                "incumbent": template.runs.incumbent,
                "template": {"path": str(template.path), "sha256": template.sha256},
                "claims_file": claims_entry,
                "logs": [{"path": r["log"], "sha256": r["sha256"] or shas.get(r["log"]), "run": r["run"],
                          "variant": r["variant"], "status": r["status"]} for r in runs],
                "figures": figures,
                "summary_metrics": list(template.summary),
                "day_dir": str(day_dir),
                "run_dir": str(run_dir),
                "date": when.strftime("%Y-%m-%d"),
                "cache": {"runs_reused": hits, "runs_computed": len(todo)},
                "started": started,
                **{k: v for k, v in stamp().items() if k != "time"},
                "finished": now_iso(),
            }
            atomic_write_text(staging / "manifest.json", json.dumps(manifest, indent=1))
            _swap_in(staging, final)
        except OutputError as err:  # name the folder the user asked for, not the hidden staging one
            shutil.rmtree(staging, ignore_errors=True)
            raise OutputError(f"{final}: check-in not written, the previous one (if any) is kept: {err}") from err
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return CheckinResult(final, records, runs, manifest, hits)


def _compact(result: dict[str, Any]) -> dict[str, Any]:
    """Hold a run's figure traces as float64 arrays instead of lists of Python floats.

    The parent keeps every run's traces until the overlays are drawn; as lists (JSON from the
    cache, pickles from the workers) they cost ~32 bytes a point, ~1.5 MiB a demo run (6
    figures x 2 x up to 4000 points), as arrays 8. Called after the result is cached (JSON).
    """
    for name, trace in result.get("series", {}).items():
        result["series"][name] = {k: np.asarray(v, dtype=float) for k, v in trace.items()}
    return result


def _dedupe_run_ids(results: list[dict[str, Any]]) -> None:
    seen: dict[str, int] = {}
    for r in results:
        rid = r["run"]["run"]
        if rid in seen:
            new = f"{rid}~{Path(r['run']['log']).stem}"
            r["run"]["run"] = new
            for rec in r["records"]:
                rec["run"] = new
        seen[rid] = 1


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


@contextlib.contextmanager
def _output_locks(day_dir: Path, final: Path, *, dated: bool) -> Iterator[None]:
    """The day's lock in the dated layout (one check-in of a day at a time), and always a lock
    on the final folder itself, so two check-ins into the same ``--out`` cannot interleave."""
    with contextlib.ExitStack() as stack:
        if dated:
            stack.enter_context(file_lock(day_dir / ".checkin.lock"))
        stack.enter_context(file_lock(final.parent / f".{final.name}.lock"))
        yield


def _clear_stale(final: Path) -> None:
    """Remove staging and swapped-out folders a killed check-in left beside ``final``.

    Only called under ``final``'s lock, so no live check-in is writing any of them.
    """
    for p in final.parent.glob(f".{globmod.escape(final.name)}.*"):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)


def _staging_dir(final: Path) -> Path:
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
        staging.chmod(DIR_MODE)
        return staging
    except OSError as err:
        raise OrchestratorError(f"{final.parent}: cannot write the check-in here: {err.strerror or err}") from err


def _swap_in(staging: Path, final: Path) -> None:
    """Replace ``final`` with ``staging`` so readers see the old or the new folder, whole
    (exchanged in one step: :func:`analysis.fsutil.replace_dir`)."""
    replace_dir(staging, final)


def _write_tables(folder: Path, records: list[dict[str, Any]]) -> None:
    import io

    import pandas as pd

    atomic_write_text(folder / "metrics.json", json.dumps(records, indent=1, default=_json_default))
    df = pd.DataFrame.from_records(records)
    atomic_write_text(folder / "metrics.csv", df.to_csv(index=False))
    buf = io.BytesIO()
    df.astype({"seed": "string", "value": "float64"}).to_parquet(buf, index=False)
    atomic_write_bytes(folder / "metrics.parquet", buf.getvalue())


#: Bump when the figures drawn from the same results change: it keys the figure cache.
FIGURES_VERSION = "2"


def _figures_key(template: Any, results: list[dict[str, Any]], keys: dict[str, str]) -> str:
    """What the overlays are drawn from: the template, each run's cached-result key (its log's
    bytes, the template's, the tool's version) with the names the figures print, matplotlib."""
    from importlib.metadata import version

    from analysis import __version__

    runs = [[keys.get(r["run"]["log"]), r["run"]["run"], r["run"]["variant"], r["run"]["targeting"],
             r["run"]["status"]] for r in results]
    blob = json.dumps([FIGURES_VERSION, __version__, version("matplotlib"), template.sha256, runs])
    return sha256_bytes(blob.encode())[:40]


def _figures_cached(template: Any, results: list[dict[str, Any]], folder: Path, cache: Path | None,
                    keys: dict[str, str]) -> list[dict[str, Any]]:
    """:func:`_draw_figures`, or a byte copy of the same figures drawn by an earlier check-in.

    Drawing is the slowest step of a check-in whose runs are all cached (~0.5 s a figure, PNG
    and PDF); the figure bytes are deterministic, so a rerun over unchanged logs and template
    copies them from ``<cache>/figures/<key>/`` instead. A damaged or partial cache entry is
    ignored (drawn again).
    """
    if cache is None or any(r["run"]["status"] == "failed" for r in results):
        return _draw_figures(template, results, folder)
    entry = cache / "figures" / _figures_key(template, results, keys)
    try:
        listed = json.loads((entry / "figures.json").read_text())
        copies = {}
        for fig in listed:
            for ext in ("png", "pdf"):
                data = (entry / Path(fig[ext]).name).read_bytes()
                if sha256_bytes(data) != fig[f"sha256_{ext}"]:
                    raise ValueError(f"{entry}: {fig[ext]} does not match its hash")
                copies[folder / Path(fig[ext]).name] = data
    except (OSError, ValueError, KeyError, TypeError):
        figures = _draw_figures(template, results, folder)
        with contextlib.suppress(OutputError, OSError):
            for fig in figures:
                for ext in ("png", "pdf"):
                    atomic_write_bytes(entry / Path(fig[ext]).name, (folder / Path(fig[ext]).name).read_bytes())
            atomic_write_text(entry / "figures.json", json.dumps(figures))  # last: marks the entry whole
        return figures
    for path, data in copies.items():
        atomic_write_bytes(path, data)
    return listed


def _draw_figures(template: Any, results: list[dict[str, Any]], folder: Path) -> list[dict[str, Any]]:
    from analysis.checkin.figures import FigureRequest, Series, assign_styles, render

    live = [r for r in results if r["run"]["status"] != "failed"]
    regimes = {r["run"]["variant"]: r["run"]["targeting"] for r in live}
    styles = assign_styles([r["run"]["variant"] for r in live], template.runs.incumbent, regimes)
    reference = next((r for r in live if r["run"]["variant"] == template.runs.incumbent), live[0] if live else None)
    out = []
    for name, fig in template.figures.items():
        series = tuple(Series(r["run"]["variant"], r["run"]["run"], np.asarray(r["series"][name]["t_s"]),
                              np.asarray(r["series"][name]["y"], dtype=float)) for r in live if name in r["series"])
        spans = tuple(tuple(s) for s in reference["spans"].get(fig.shade, [])) if reference and fig.shade else ()
        req = FigureRequest(name=name, kind=fig.kind, title=fig.title, ylabel=fig.ylabel, yscale=fig.yscale,
                            series=series, shade=spans, shade_label=f"{fig.shade} window" if fig.shade else "",
                            hlines=fig.hlines)
        png, pdf = render(req, styles, folder)
        out.append({"name": name, "png": f"figures/{png.name}", "pdf": f"figures/{pdf.name}", "title": fig.title,
                    "signal": fig.signal, "sha256_png": sha256_file(png), "sha256_pdf": sha256_file(pdf),
                    "variants": sorted({s.variant for s in series})})
    return out


# --- terminal summary -----------------------------------------------------------------

def summary_table(result: CheckinResult, metrics: list[str] | None = None) -> str:
    """Variants as rows, key metrics as columns (mean over a variant's runs), incumbent marked."""
    manifest = result.manifest
    metrics = metrics or manifest["summary_metrics"]
    incumbent = manifest["incumbent"]
    by: dict[str, dict[str, list[float]]] = {}
    status: dict[str, set[str]] = {}
    for run in result.runs:
        status.setdefault(run["variant"], set()).add(run["status"])
    for rec in result.records:
        if rec["metric"] in metrics and rec["value"] is not None:
            by.setdefault(rec["variant"], {}).setdefault(rec["metric"], []).append(rec["value"])
    variants = [v for v in dict.fromkeys(r["variant"] for r in result.runs)]
    variants.sort(key=lambda v: (v != incumbent, v))
    header = ["variant", "runs"] + metrics
    rows = []
    for v in variants:
        n_runs = sum(1 for r in result.runs if r["variant"] == v)
        mark = "* " if v == incumbent else "  "
        bad = "" if status[v] == {"ok"} else f" [{','.join(sorted(status[v] - {'ok'}))}]"
        row = [mark + v + bad, str(n_runs)]
        for m in metrics:
            vals = by.get(v, {}).get(m)
            row.append(_fmt(float(np.mean(vals))) if vals else "-")
        rows.append(row)
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    line = lambda r: "  ".join(str(x).ljust(w) if i == 0 else str(x).rjust(w) for i, (x, w) in enumerate(zip(r, widths)))
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows]
                     + [f"* incumbent ({incumbent}); values are means over a variant's runs"])


def _fmt(x: float) -> str:
    if x == 0 or 1e-3 <= abs(x) < 1e4:
        return f"{x:.4g}"
    return f"{x:.3e}"


def main(args: argparse.Namespace) -> int:
    """``checkin run``."""
    result = run_checkin(
        args.template, logs=args.logs, out=args.out, jobs=args.jobs, scheduler=args.scheduler,
        cache_dir=False if args.no_cache else args.cache, date=args.date,
    )
    print(summary_table(result))
    bad = [r for r in result.runs if r["status"] != "ok"]
    for r in bad:
        print(f"  run {r['run']} ({r['variant']}): {r['status']}: {'; '.join(r['reasons'])}", file=sys.stderr)
    print(f"check-in written to {result.checkin_dir}")
    return 0
