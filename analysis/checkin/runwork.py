"""The per-run work of a check-in: one log in, one :class:`RunResult` out.

:func:`process_run` opens one MCAP log, reads the run's identity from its metadata, evaluates
the template's signals, recomputes the witnesses with Pinocchio, applies every metric's
reducer in its window, sketches each metric's signal in its window as quantiles (for the
report's distribution figures) and thins the traces the figures need into envelopes. It returns plain data (records
of :mod:`analysis.contract.records` plus traces), so it runs the same in this process, a local
process pool or a dask.distributed worker, and its result can be cached by content hash
(:meth:`RunResult.to_dict`).

A bad run never raises: its status is ``failed`` (nothing could be computed) or ``damaged``
(computed from what a log with damaged bytes still holds: ``Log.damage``), with the reasons
listed. What an intact log's signals lack (empty topics, out-of-order or repeated log times,
NaN/inf, clock samples without a source sample) is said in the reasons
(:mod:`analysis.checkin.quality`) and weighs on each metric as its **coverage**: the fraction
of its window's clock samples at which its signal had a value (:attr:`MetricRecord.coverage`),
low below the metric's ``min_coverage``.
"""
from __future__ import annotations

import json
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from analysis.checkin.alignment import is_latched
from analysis.checkin.quality import signal_notes, signal_problems
from analysis.checkin.signals import Signals, evaluate_signals, window_mask
from analysis.checkin.witness_check import check_witnesses
from analysis.contract.records import (
    QUANTILE_LEVELS,
    DamageRecord,
    DistributionRecord,
    IdentitySource,
    Json,
    MetricRecord,
    RunRecord,
    SpecNote,
    WitnessSummary,
)
from analysis.errors import CheckinError
from analysis.fsutil import is_text, texts
from analysis.ingest import Damage, Log, open_log
from analysis.plots.envelope import Envelope, envelope
from analysis.provenance import sha256_bytes
from analysis.schema.reducers import reduce
from analysis.schema.template import MetricSpec, RunsSpec, Template, load_template

#: Bump when what process_run computes changes: it keys the result cache.
WORK_VERSION = "7"
#: How the status of a metric record whose window selected nothing in its run begins.
EMPTY_WINDOW = "empty window: "

#: Templates already validated in this process, by (resolved path, sha256 of the bytes): a
#: worker checking in many runs of one template parses and validates its YAML once (~55 ms a
#: parse on the demo template, as much as the rest of a 60 s run's work).
_TEMPLATES: dict[tuple[str, str], Template] = {}

Spans = tuple[tuple[float, float], ...]


def _floats(values: Any) -> np.ndarray:
    """A cached JSON list (null for NaN) as float64."""
    return np.asarray([np.nan if v is None else v for v in values], dtype=float)


def _json_floats(a: np.ndarray) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in a.tolist()]


@dataclass(frozen=True)
class RunResult:
    """Everything one run contributes to a check-in: its record, its metric records, the
    thinned figure traces (figure name -> envelope), the spans of its windows (window name ->
    (start, end) times), for shading, and the quantile sketch of each metric's signal in its
    window."""

    run: RunRecord
    records: tuple[MetricRecord, ...]
    series: Mapping[str, Envelope]
    spans: Mapping[str, Spans]
    distributions: tuple[DistributionRecord, ...] = ()

    def to_dict(self) -> dict[str, Json]:
        series: dict[str, Json] = {}
        for k, v in self.series.items():
            entry: dict[str, Json] = {"t_s": v.t_s.tolist(), "y": _json_floats(v.y)}
            if v.thinned:
                entry.update(lo=_json_floats(v.lo), hi=_json_floats(v.hi))
            series[k] = entry
        return {"run": self.run.to_dict(), "records": [r.to_dict() for r in self.records], "series": series,
                "spans": {k: [list(s) for s in v] for k, v in self.spans.items()},
                "distributions": [d.to_dict() for d in self.distributions]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunResult:
        """The inverse of :meth:`to_dict` (the result cache); raises ContractError/KeyError/
        TypeError/ValueError on a malformed entry."""
        series = {}
        for k, v in data["series"].items():
            y = _floats(v["y"])
            series[k] = Envelope(np.asarray(v["t_s"], dtype=float), y, _floats(v["lo"]) if "lo" in v else y,
                                 _floats(v["hi"]) if "hi" in v else y)
        spans = {k: tuple((float(a), float(b)) for a, b in v) for k, v in data["spans"].items()}
        distributions = tuple(DistributionRecord.from_dict(d, levels=len(QUANTILE_LEVELS)) for d in data["distributions"])
        return cls(RunRecord.from_dict(data["run"]), tuple(MetricRecord.from_dict(r) for r in data["records"]),
                   series, spans, distributions)

    def moved_to(self, log: str) -> RunResult:
        """The same result for the same bytes found at another path."""
        return replace(self, run=replace(self.run, log=log))

    def renamed(self, run_id: str) -> RunResult:
        """The same result under another run id (two logs claiming one id)."""
        return replace(self, run=replace(self.run, run=run_id),
                       records=tuple(replace(r, run=run_id) for r in self.records),
                       distributions=tuple(replace(d, run=run_id) for d in self.distributions))


def cached_template(template_path: str | Path) -> Template:
    """:func:`~analysis.schema.template.load_template`, memoised per process on the file's bytes.

    An edited template (different bytes) is read again; the memo holds a few entries at most.

    Raises:
        TemplateError: as ``load_template`` (errors are never memoised).
    """
    path = Path(template_path)
    try:
        key = (str(path.resolve()), sha256_bytes(path.read_bytes()))
    except OSError:
        return load_template(path)  # let load_template word the error
    template = _TEMPLATES.get(key)
    if template is None:
        template = load_template(path)
        if len(_TEMPLATES) >= 8:
            _TEMPLATES.clear()
        _TEMPLATES[key] = template
    return template


# --- identity ------------------------------------------------------------------------

@dataclass(frozen=True)
class Identity:
    """Who a run is, from its log's metadata (or, failing that, its file name)."""

    run: str
    variant: str
    seed: int | str | None
    regime: dict[str, str]
    params: dict[str, Json]
    mission_id: str | None
    source: IdentitySource
    reasons: tuple[str, ...]
    code_commit: str | None = None


#: YAML/JSON booleans written for on/off regime values
_ON_OFF = {"True": "on", "False": "off", "true": "on", "false": "off"}


def run_identity(metadata: Mapping[str, Mapping[str, str]], spec: RunsSpec, path: Path) -> Identity:
    """Variant, seed, regime and parameters from the log's metadata record ``spec.metadata``.

    A regime key is read from the record, else from its ``params`` JSON; a key found in
    neither is ``"unknown"``, said in the reasons. Without the record, variant and run come
    from the file name, said in the reasons too. The record's ``git_commit`` (the commit of the
    code that flew the run) is kept as the run's ``code_commit``.
    """
    reasons: list[str] = []
    meta: dict[str, str] = dict(metadata.get(spec.metadata, {})) if spec.metadata else {}
    if spec.metadata and not meta:
        reasons.append(f"no metadata record '{spec.metadata}': variant and run taken from the file name '{path.stem}'")
    params: dict[str, Json] = {}
    if "params" in meta:
        try:
            loaded = json.loads(meta["params"])
            params = loaded if isinstance(loaded, dict) else {}
        except ValueError:
            reasons.append(f"metadata '{spec.metadata}'.params is not JSON")
    regime: dict[str, str] = {}
    for key in spec.regime_keys:
        value = meta.get(key, params.get(key))
        if value is None:
            reasons.append(f"regime key '{key}' is not in the log's metadata: '{key}' is unknown for this run")
            regime[key] = "unknown"
        else:
            regime[key] = _ON_OFF.get(str(value), str(value))
    seed = meta.get(spec.seed_key)
    variant = meta.get(spec.variant_key)
    return Identity(
        run=meta.get("run_id") or path.stem,
        variant=variant or path.stem,
        seed=int(seed) if seed is not None and seed.lstrip("-").isdigit() else seed,
        regime=regime,
        params=params,
        mission_id=meta.get("mission_id"),
        source="metadata" if variant else "file name",
        reasons=tuple(reasons),
        code_commit=meta.get("git_commit") or None,
    )


# --- records -------------------------------------------------------------------------

def _record(run: RunRecord, metric: MetricSpec, value: float | None, unit: str, n: int, n_nonfinite: int,
            status: str, coverage: float | None = None) -> MetricRecord:
    return MetricRecord(run=run.run, variant=run.variant, seed=run.seed, regime=run.regime, metric=metric.name,
                        value=None if value is None or not np.isfinite(value) else float(value), unit=unit,
                        reducer=metric.reducer, params=dict(metric.params), signal=metric.signal, window=metric.window,
                        n=int(n), n_nonfinite=int(n_nonfinite), status=status, coverage=coverage,
                        min_coverage=metric.min_coverage)


def _witness_record(run: RunRecord, metric: str, value: float, unit: str, n: int, coverage: float | None,
                    min_coverage: float) -> MetricRecord:
    return MetricRecord(run=run.run, variant=run.variant, seed=run.seed, regime=run.regime, metric=metric,
                        value=None if not np.isfinite(value) else float(value), unit=unit, reducer="witness", params={},
                        signal="q", window=None, n=int(n), n_nonfinite=0, status="ok", coverage=coverage,
                        min_coverage=min_coverage)


def _damage_record(d: Damage) -> DamageRecord:
    return DamageRecord(kind=d.kind, offset=d.offset, detail=d.detail, topics=tuple(d.topics), first_ns=d.first_ns,
                        last_ns=d.last_ns, count=d.count)


def as_text(result: RunResult, log_path: str) -> RunResult:
    """``result`` with every string valid text when ``log_path`` is a name holding bytes that are
    not UTF-8 (its ``log``, a run or variant named by the file, the reasons and damage quoting
    it: :func:`analysis.fsutil.fs_text`), so every output can hold it."""
    return result if is_text(log_path) else texts(result)


def failed_result(log_path: str, template: Template, reason: str, sha256: str | None = None) -> RunResult:
    """The result of a run whose work never came back or could not start: status ``failed``,
    identity from the file name, one null record per metric, so the check-in completes
    around it.

    Args:
        log_path: the run's log.
        template: the loaded template (its metrics name the records).
        reason: why, one line (goes to the run's reasons and every record's status).
        sha256: the log's hash when it is known.
    """
    path = Path(log_path)
    run = RunRecord(run=path.stem, variant=path.stem, seed=None, regime={k: "unknown" for k in template.runs.regime_keys},
                    params={}, mission_id=None, log=str(path), sha256=sha256, status="failed", reasons=(reason,),
                    identity="file name")
    records = tuple(_record(run, m, None, m.unit, 0, 0, f"run failed: {reason}") for m in template.metrics.values())
    return as_text(RunResult(run, records, {}, {}), log_path)


# --- the work ------------------------------------------------------------------------

def reference_fetch(path: str | Path) -> Callable[[str, list[str]], dict[str, np.ndarray]]:
    """A ``Log.arrays``-like fetch built on mcap-ros2-support's decoder, one message at a time.

    The slow, independent reference: benchmarks time the check-in with it in place of our
    ingest, and a test checks that both give the same metrics.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    cache: dict[str, dict[str, np.ndarray]] = {}

    def leaf(obj: Any, name: str) -> Any:
        for part in name.split("."):
            obj = getattr(obj, part)
        return obj

    def fetch(topic: str, fields: list[str]) -> dict[str, np.ndarray]:
        key = topic + "|" + ",".join(fields)
        if key not in cache:
            times: list[int] = []
            cols: dict[str, list[Any]] = {f: [] for f in fields}
            with open(path, "rb") as fh:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _, _, msg, ros in reader.iter_decoded_messages(topics=[topic], log_time_order=True):
                    times.append(msg.log_time)
                    for f in fields:
                        cols[f].append(leaf(ros, f))
            if not times:
                raise CheckinError(f"{path}: no messages on topic {topic}")
            out = {"log_time_ns": np.asarray(times, dtype=np.int64)}
            out.update({f: np.asarray(v) for f, v in cols.items()})
            cache[key] = out
        return cache[key]

    return fetch


def _spans(t_s: np.ndarray, mask: np.ndarray) -> Spans:
    """Contiguous True stretches of ``mask`` as (start, end) times."""
    if not mask.any():
        return ()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return tuple((float(t_s[a]), float(t_s[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True))


def _read(path: Path, template: Template, cache_dir: str | None, decoder: str,
          sha256: str | None) -> tuple[Log, RunRecord, Signals]:
    """Open the log, read the run's identity and evaluate the signals (raises CheckinError)."""
    log = open_log(path, cache_dir=cache_dir if cache_dir else False, sha256=sha256)
    ident = run_identity(log.metadata, template.runs, path)
    notes = tuple(SpecNote(n.kind, n.detail, n.offset) for n in log.spec_notes)
    run = RunRecord(run=ident.run, variant=ident.variant, seed=ident.seed, regime=ident.regime, params=ident.params,
                    mission_id=ident.mission_id, log=str(path), sha256=sha256 or log.sha256, status="ok",
                    reasons=ident.reasons, identity=ident.source, spec_notes=notes, code_commit=ident.code_commit)
    try:
        latched = {c.topic for c in log.channels if is_latched(c.metadata)}
        if decoder == "native":  # one pass over the chunks for every topic the template names
            signals = evaluate_signals(template, log.arrays, source=str(path), read=log.read, latched=latched)
        else:
            signals = evaluate_signals(template, reference_fetch(path), source=str(path), latched=latched)
    except CheckinError as err:
        raise _Failed(run, log, str(err)) from err
    return log, run, signals


class _Failed(Exception):
    """The signals could not be built; carries what is known of the run so far."""

    def __init__(self, run: RunRecord, log: Log, reason: str) -> None:
        super().__init__(reason)
        self.run, self.log, self.reason = run, log, reason


def _with_damage(run: RunRecord, log: Log) -> RunRecord:
    """The run with the log's damage (found at open and while decoding) and its status."""
    damage = tuple(_damage_record(d) for d in log.damage)
    if not damage:
        return run
    lost = sum(d.count or 0 for d in damage)
    reason = (f"damaged log: {len(damage)} problem(s)" + (f", {lost} messages lost" if lost else "")
              + f", e.g. {damage[0].detail}")
    status = "damaged" if run.status == "ok" else run.status
    return replace(run, damage=damage, status=status, reasons=(*run.reasons, reason))


def _masks(template: Template, signals: Signals, where: str) -> dict[str, np.ndarray | CheckinError]:
    masks: dict[str, np.ndarray | CheckinError] = {}
    for wname, wspec in template.windows.items():
        try:
            masks[wname] = window_mask(signals, wspec, source=where)
        except CheckinError as err:
            masks[wname] = err
    return masks


def _has_value(values: np.ndarray) -> np.ndarray:
    """Per clock sample: the signal has a value there (finite; text: not None)."""
    if values.dtype == object:
        return np.fromiter((v is not None for v in values), bool, len(values))
    if values.dtype == bool:
        return np.ones(len(values), bool)
    v = values.astype(np.float64, copy=False)
    return np.asarray(np.isfinite(v) if v.ndim == 1 else np.isfinite(v.reshape(len(v), -1)).all(axis=1), bool)


def coverage(values: np.ndarray, window: np.ndarray) -> float:
    """The fraction of the window's clock samples at which ``values`` has a value (1.0 for a
    signal logged on the clock without a hole; NaN logged, no source sample within tolerance,
    before the topic's first message or after its last: no value)."""
    n = int(np.count_nonzero(window))
    return float(np.count_nonzero(_has_value(np.asarray(values)[window]))) / n if n else 0.0


def _metric_records(template: Template, run: RunRecord, signals: Signals,
                    masks: Mapping[str, np.ndarray | CheckinError]) -> list[MetricRecord]:
    out = []
    for metric in template.metrics.values():
        window = masks[metric.window]
        if isinstance(window, CheckinError):
            out.append(_record(run, metric, None, metric.unit, 0, 0, f"{EMPTY_WINDOW}{window}"))
            continue
        cov = coverage(signals.values[metric.signal], window)
        # before its topic's first message and after its last a signal has no data: not reduced
        edges = signals.edges.get(metric.signal)
        mask = window & ~edges if edges is not None else window
        if not mask.any():
            out.append(_record(run, metric, None, metric.unit, 0, 0,
                               f"{EMPTY_WINDOW}window '{metric.window}' holds no sample of signal "
                               f"'{metric.signal}' (its topic has no message in the window)", cov))
            continue
        values = np.asarray(signals.values[metric.signal])[mask]
        try:
            red = reduce(metric.reducer, values, signals.t_s[mask], metric.params, signals.units.get(metric.signal, ""))
        except CheckinError as err:
            out.append(_record(run, metric, None, metric.unit, int(mask.sum()), 0,
                               f"run {run.run}, window {metric.window}: {err}", cov))
            continue
        status = "ok" if red.n_nonfinite == 0 else f"{red.n_nonfinite} non-finite samples"
        out.append(_record(run, metric, red.value, metric.unit or red.unit, red.n, red.n_nonfinite, status, cov))
    return out


def _witnesses(template: Template, run: RunRecord, signals: Signals,
               masks: Mapping[str, np.ndarray | CheckinError]) -> tuple[RunRecord, list[MetricRecord]]:
    """The witness check's summary and records (a check that cannot run is a reason, not a failure)."""
    spec = template.witnesses
    if spec is None:
        return run, []
    wmask = masks.get(spec.window)
    try:
        wc = check_witnesses(spec, signals, None if isinstance(wmask, CheckinError) else wmask)
    except CheckinError as err:
        return replace(run, reasons=(*run.reasons, f"witness check skipped: {err}")), []
    summary: WitnessSummary = wc.summary
    reasons = run.reasons
    if summary.flagged:
        reasons = (*reasons, "logged witnesses disagree with the physics: " + ", ".join(summary.flagged))
    n_window = int(np.count_nonzero(wmask)) if isinstance(wmask, np.ndarray) else len(signals.t_s)
    cov = wc.n / n_window if n_window else 0.0
    records = [_witness_record(run, name, value, unit, wc.n, cov, template.alignment.min_coverage)
               for name, value, unit in wc.metrics]
    return replace(run, witness_check=summary, reasons=reasons), records


def _traces(template: Template, signals: Signals,
            masks: Mapping[str, np.ndarray | CheckinError]) -> tuple[dict[str, Envelope], dict[str, Spans]]:
    series: dict[str, Envelope] = {}
    spans: dict[str, Spans] = {}
    for fname, fig in template.figures.items():
        series[fname] = envelope(signals.t_s, np.asarray(signals.values[fig.signal], dtype=float))
        mask = masks.get(fig.shade) if fig.shade else None
        if fig.shade and isinstance(mask, np.ndarray):
            spans[fig.shade] = _spans(signals.t_s, mask)
    return series, spans


def _sketch(values: np.ndarray) -> tuple[int, int, tuple[float, ...]]:
    """(finite samples, non-finite samples, quantiles at QUANTILE_LEVELS to 7 significant
    digits: enough for a figure, and a third of the JSON a float's repr takes)."""
    finite = values[np.isfinite(values)]
    if not finite.size:
        return 0, int(values.size), ()
    q = np.quantile(finite, QUANTILE_LEVELS)
    return int(finite.size), int(values.size - finite.size), tuple(float(f"{x:.7g}") for x in q)


def _distributions(template: Template, run: RunRecord, signals: Signals,
                   masks: Mapping[str, np.ndarray | CheckinError]) -> tuple[DistributionRecord, ...]:
    """The quantile sketch of every metric's (signal, window), numeric 1-D signals only, of the
    samples the metric reduces (the window, without the signal's no-data edges)."""
    out = []
    for signal, window in dict.fromkeys((m.signal, m.window) for m in template.metrics.values()):
        mask = masks.get(window)
        values = signals.values.get(signal)
        if not isinstance(mask, np.ndarray) or values is None or values.ndim != 1 or values.dtype.kind not in "biuf":
            continue
        edges = signals.edges.get(signal)
        keep = mask & ~edges if edges is not None else mask
        n, n_bad, q = _sketch(np.asarray(values[keep], dtype=float))
        out.append(DistributionRecord(run=run.run, variant=run.variant, seed=run.seed, regime=run.regime, signal=signal,
                                      window=window, unit=signals.units.get(signal, ""), n=n, n_nonfinite=n_bad,
                                      quantiles=q))
    return tuple(out)


def process_run(log_path: str, sha256: str | None = None, *, template_path: str, cache_dir: str | None = None,
                decoder: str = "native") -> RunResult:
    """Check in one run. See the module docstring; never raises for a bad log.

    Args:
        log_path: the run's MCAP log (any name the file system allows: the result names it as
            :func:`analysis.fsutil.fs_text`, see :func:`as_text`).
        sha256: the log's content hash when the caller has just computed it (not hashed again).
        template_path: the check-in template (parsed once per process).
        cache_dir: the ingest column cache folder, None for no cache.
        decoder: ``native`` (our ingest) or ``mcap-ros2`` (:func:`reference_fetch`, for
            benchmarks and cross-checks).
    """
    return as_text(_process_run(log_path, sha256, template_path=template_path, cache_dir=cache_dir, decoder=decoder),
                   log_path)


def _process_run(log_path: str, sha256: str | None, *, template_path: str, cache_dir: str | None,
                 decoder: str) -> RunResult:
    template = cached_template(template_path)
    path = Path(log_path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # damage is reported through log.damage instead
            log, run, signals = _read(path, template, cache_dir, decoder, sha256)
    except _Failed as failed:  # the log opened: keep its identity and damage
        run = _with_damage(failed.run, failed.log)
        run = replace(run, status="failed", reasons=(*run.reasons, failed.reason))
        records = tuple(_record(run, m, None, m.unit, 0, 0, "run failed") for m in template.metrics.values())
        return RunResult(run, records, {}, {})
    except CheckinError as err:  # the log did not open
        result = failed_result(str(path), template, str(err), sha256)
        records = tuple(replace(r, status="run failed") for r in result.records)
        return replace(result, records=records)
    run = replace(_with_damage(run, log), samples=int(len(signals.t_s)))  # a bad chunk is found when first read
    # what the intact bytes' signals lack is said, and weighs on each metric's coverage: damaged
    # means damaged bytes only
    notes = (*signal_problems(template, signals, log), *signal_notes(template, signals))
    run = replace(run, reasons=(*run.reasons, *notes))
    masks = _masks(template, signals, f"{path} (run {run.run})")
    metric_records = _metric_records(template, run, signals, masks)
    run, witness_records = _witnesses(template, run, signals, masks)
    series, spans = _traces(template, signals, masks)
    distributions = _distributions(template, run, signals, masks)
    return RunResult(run, (*metric_records, *witness_records), series, spans, distributions)
