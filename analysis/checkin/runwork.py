"""The per-run work of a check-in: one log in, plain data out.

:func:`process_run` opens one MCAP log, evaluates the template's signals, recomputes the
witnesses with Pinocchio, applies every metric's reducer in its window and thins the traces
the figures need. It returns a JSON-able dict, so it runs the same in this process, a local
process pool or a dask.distributed worker, and its result can be cached by content hash.

A bad run never raises: its ``run["status"]`` is ``failed`` (nothing could be computed) or
``damaged`` (computed from what the damaged log still holds, or from signals with holes:
empty topics, out-of-order or repeated log times, NaN/inf, unaligned samples; see
:mod:`analysis.checkin.quality`), with the reasons listed.
"""
from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from analysis.errors import CheckinError

#: Bump when what process_run computes changes: it keys the result cache.
WORK_VERSION = "2"

#: Templates already validated in this process, by (resolved path, sha256 of the bytes): a
#: worker checking in many runs of one template parses and validates its YAML once (~55 ms a
#: parse on the demo template, as much as the rest of a 60 s run's work).
_TEMPLATES: dict[tuple[str, str], Any] = {}


def cached_template(template_path: str | Path) -> Any:
    """:func:`~analysis.checkin.template.load_template`, memoised per process on the file's bytes.

    An edited template (different bytes) is read again; the memo holds a few entries at most.

    Raises:
        TemplateError: as ``load_template`` (errors are never memoised).
    """
    from analysis.checkin.template import load_template
    from analysis.provenance import sha256_bytes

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


def _spans(t_s: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Contiguous True stretches of ``mask`` as (start, end) times."""
    if not mask.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(float(t_s[a]), float(t_s[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def run_identity(log: Any, template: Any, path: Path) -> dict[str, Any]:
    """Variant, seed, regime and parameters from the log's metadata record."""
    spec = template.runs
    meta = dict(log.metadata.get(spec.metadata, {}))
    reasons = [] if meta else [f"no metadata record '{spec.metadata}': variant taken from the file name"]
    params: dict[str, Any] = {}
    if "params" in meta:
        try:
            params = json.loads(meta["params"])
        except ValueError:
            reasons.append(f"metadata '{spec.metadata}'.params is not JSON")
    regime = {k: str(meta.get(k, params.get(f"mission.{k}", "unknown"))) for k in spec.regime_keys}
    for k, v in regime.items():  # YAML/JSON booleans for on/off
        regime[k] = {"True": "on", "False": "off", "true": "on", "false": "off"}.get(v, v)
    seed = meta.get(spec.seed_key)
    return {
        "run": meta.get("run_id") or path.stem,
        "variant": meta.get(spec.variant_key) or path.stem,
        "seed": int(seed) if seed is not None and str(seed).lstrip("-").isdigit() else seed,
        "regime": regime,
        "targeting": regime.get("targeting", "unknown"),
        "params": params,
        "mission_id": meta.get("mission_id"),
        "reasons": reasons,
    }


def reference_fetch(path: str | Path):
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
            times, cols = [], {f: [] for f in fields}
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


def process_run(log_path: str, template_path: str, cache_dir: str | None | bool = None,
                decoder: str = "native") -> dict[str, Any]:
    """Check in one run. See the module docstring; never raises for a bad log.

    Args:
        decoder: ``native`` (our ingest) or ``mcap-ros2`` (:func:`reference_fetch`, for
            benchmarks and cross-checks).
    """
    from analysis import open_log
    from analysis.checkin.quality import signal_problems
    from analysis.checkin.reducers import reduce
    from analysis.checkin.signals import evaluate_signals, window_mask
    template = cached_template(template_path)
    path = Path(log_path)
    run: dict[str, Any] = {"run": path.stem, "variant": path.stem, "seed": None, "regime": {},
                           "targeting": "unknown", "params": {}, "log": str(path), "sha256": None,
                           "status": "ok", "reasons": [], "damage": [], "witness_check": None, "samples": 0}
    out: dict[str, Any] = {"run": run, "records": [], "series": {}, "spans": {}}
    log = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # damage is reported through log.damage instead
            log = open_log(path, cache_dir=cache_dir)
            run["sha256"] = log.sha256
            ident = run_identity(log, template, path)
            run.update({k: v for k, v in ident.items() if k != "reasons"})
            run["reasons"] += ident["reasons"]
            if decoder == "native":  # one pass over the chunks for every topic the template names
                signals = evaluate_signals(template, log.arrays, source=str(path), read=log.read)
            else:
                signals = evaluate_signals(template, reference_fetch(path), source=str(path))
    except CheckinError as err:
        run["status"] = "failed"
        run["reasons"].append(str(err))
        out["records"] = [_record(run, m, None, m.unit, 0, 0, "run failed") for m in template.metrics.values()]
        return out
    finally:  # after decoding: a bad chunk is found (CRC) when it is first read
        if log is not None:
            _note_damage(run, log)

    run["samples"] = int(len(signals.t_s))
    problems = signal_problems(template, signals, log)  # empty topics, time order, NaN/inf, unaligned
    if problems:
        run["reasons"] += problems
        run["status"] = "damaged" if run["status"] == "ok" else run["status"]
    masks: dict[str, np.ndarray | CheckinError] = {}
    for wname, wspec in template.windows.items():
        try:
            masks[wname] = window_mask(signals, wspec, source=f"{path} (run {run['run']})")
        except CheckinError as err:
            masks[wname] = err
    for metric in template.metrics.values():
        mask = masks[metric.window]
        if isinstance(mask, CheckinError):
            out["records"].append(_record(run, metric, None, metric.unit, 0, 0, str(mask)))
            continue
        values = np.asarray(signals.values[metric.signal])[mask]
        try:
            red = reduce(metric.reducer, values, signals.t_s[mask], metric.params, signals.units.get(metric.signal, ""))
        except CheckinError as err:
            out["records"].append(_record(run, metric, None, metric.unit, int(mask.sum()), 0,
                                          f"run {run['run']}, window {metric.window}: {err}"))
            continue
        status = "ok" if red.n_nonfinite == 0 else f"{red.n_nonfinite} non-finite samples"
        out["records"].append(_record(run, metric, red.value, metric.unit or red.unit, red.n, red.n_nonfinite, status))

    if template.witnesses is not None:
        from analysis.checkin.witness_check import check_witnesses

        try:
            wmask = masks.get(template.witnesses.window)
            wc = check_witnesses(template.witnesses, signals, None if isinstance(wmask, CheckinError) else wmask)
            run["witness_check"] = wc.summary
            out["records"].extend(_extra_record(run, name, value, unit, wc.n) for name, value, unit in wc.metrics)
            if wc.summary["flagged"]:
                run["reasons"].append("logged witnesses disagree with the physics: " + ", ".join(wc.summary["flagged"]))
        except CheckinError as err:
            run["reasons"].append(f"witness check skipped: {err}")

    from analysis.checkin.figures import decimate

    for fname, fig in template.figures.items():
        t, y = decimate(signals.t_s, np.asarray(signals.values[fig.signal], dtype=float))
        out["series"][fname] = {"t_s": t.tolist(), "y": y.tolist()}
        if fig.shade and not isinstance(masks.get(fig.shade), CheckinError):
            out["spans"][fig.shade] = _spans(signals.t_s, masks[fig.shade])
    return out


def _note_damage(run: dict[str, Any], log: Any) -> None:
    run["damage"] = [_damage_dict(d) for d in log.damage]
    if run["damage"]:
        lost = sum(d.get("count") or 0 for d in run["damage"])
        if run["status"] == "ok":
            run["status"] = "damaged"
        run["reasons"].append(f"damaged log: {len(run['damage'])} problem(s)"
                              + (f", {lost} messages lost" if lost else "")
                              + f", e.g. {run['damage'][0].get('detail', '')}")


def failed_result(log_path: str, template: Any, reason: str) -> dict[str, Any]:
    """The result of a run whose work never came back (its worker died): status ``failed``,
    identity from the file name, one null record per metric, the same shape as
    :func:`process_run`'s, so the check-in completes around it.

    Args:
        log_path: the run's log.
        template: the loaded template (its metrics name the records).
        reason: why, one line (goes to ``run["reasons"]`` and every record's status).
    """
    path = Path(log_path)
    run: dict[str, Any] = {"run": path.stem, "variant": path.stem, "seed": None, "regime": {},
                           "targeting": "unknown", "params": {}, "log": str(path), "sha256": None,
                           "status": "failed", "reasons": [reason], "damage": [], "witness_check": None, "samples": 0}
    records = [_record(run, m, None, m.unit, 0, 0, f"run failed: {reason}") for m in template.metrics.values()]
    return {"run": run, "records": records, "series": {}, "spans": {}}


def _damage_dict(d: Any) -> dict[str, Any]:
    if isinstance(d, dict):
        return d
    fields = ("kind", "offset", "detail", "topics", "first_ns", "last_ns", "count")
    return {f: (list(v) if isinstance(v := getattr(d, f, None), (tuple, set)) else v) for f in fields}


def _finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN/inf: a non-finite reduction is stored as null (its status says why)."""
    return None if value is None or not np.isfinite(value) else float(value)


def _record(run: dict, metric: Any, value: float | None, unit: str, n: int, n_nonfinite: int, status: str) -> dict[str, Any]:
    return {
        "run": run["run"], "variant": run["variant"], "seed": run["seed"], "targeting": run["targeting"],
        "metric": metric.name, "value": _finite_or_none(value),
        "unit": unit, "reducer": metric.reducer, "signal": metric.signal, "window": metric.window,
        "n": int(n), "n_nonfinite": int(n_nonfinite), "status": status,
    }


def _extra_record(run: dict, metric: str, value: float, unit: str, n: int) -> dict[str, Any]:
    return {
        "run": run["run"], "variant": run["variant"], "seed": run["seed"], "targeting": run["targeting"],
        "metric": metric, "value": _finite_or_none(value), "unit": unit, "reducer": "witness", "signal": "q",
        "window": None, "n": int(n), "n_nonfinite": 0, "status": "ok",
    }
