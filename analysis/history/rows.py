"""A check-in as the history store's rows: one function from a loaded folder to columns.

The check-in is read through the contract (:func:`analysis.contract.folder.load_checkin`);
nothing here opens a check-in file itself except to hash its manifest. Columns are plain
Python lists, one per table column in the order of :data:`analysis.history.store.TABLES`.
"""
from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.contract.folder import Checkin, better_directions
from analysis.contract.headline import excluded_why
from analysis.provenance import sha256_file


def regime_text(regime: Mapping[str, str]) -> str:
    """``key=value`` per regime key (keys sorted, comma-separated; empty without regime keys)."""
    return ",".join(f"{k}={regime[k]}" for k in sorted(regime))


def params_json(params: Mapping[str, Any]) -> str:
    return json.dumps(dict(params), sort_keys=True, separators=(",", ":"), default=str)



@dataclass(frozen=True)
class CheckinRows:
    """The rows one check-in adds to each table (column name -> values)."""

    checkins: dict[str, list[Any]]
    runs: dict[str, list[Any]]
    params: dict[str, list[Any]]
    metrics: dict[str, list[Any]]
    verdicts: dict[str, list[Any]]


def _seed(seed: int | str | None) -> str | None:
    return None if seed is None else str(seed)


def checkin_rows(checkin: Checkin, key: str, fingerprint: str) -> CheckinRows:
    """The rows of ``checkin``, stored under ``key`` (its folder relative to the output root)."""
    m = checkin.manifest
    checkins: dict[str, list[Any]] = {
        "checkin_key": [key], "checkin_id": [m.checkin_id], "experiment": [m.experiment], "night": [m.date],
        "started": [m.started], "finished": [m.finished], "template_path": [m.template.path],
        "template_sha256": [m.template.sha256], "tool_version": [m.tool_version], "git_commit": [m.git_commit],
        "partial": [m.partial], "incumbent": [m.incumbent], "summary_metrics": [json.dumps(list(m.summary_metrics))],
        "regime_keys": [json.dumps(list(m.regime_keys))], "better": [json.dumps(better_directions(checkin), sort_keys=True)],
        "manifest_sha256": [sha256_file(checkin.paths.manifest)], "fingerprint": [fingerprint],
    }
    runs: dict[str, list[Any]] = {k: [] for k in ("checkin_key", "run", "variant", "seed", "regime", "params_sha256",
                                                  "code_commit", "status", "log_sha256")}
    params: dict[str, list[Any]] = {"params_sha256": [], "params": []}
    for r in checkin.runs:
        text = params_json(r.params)
        sha = hashlib.sha256(text.encode()).hexdigest()
        if sha not in params["params_sha256"]:
            params["params_sha256"].append(sha)
            params["params"].append(text)
        for col, value in (("checkin_key", key), ("run", r.run), ("variant", r.variant), ("seed", _seed(r.seed)),
                           ("regime", regime_text(r.regime)), ("params_sha256", sha), ("code_commit", r.code_commit),
                           ("status", r.status), ("log_sha256", r.sha256)):
            runs[col].append(value)
    n = len(checkin.metrics)
    metrics: dict[str, list[Any]] = {
        "checkin_key": [key] * n,
        "run": [x.run for x in checkin.metrics],
        "variant": [x.variant for x in checkin.metrics],
        "seed": [_seed(x.seed) for x in checkin.metrics],
        "regime": [regime_text(x.regime) for x in checkin.metrics],
        "metric": [x.metric for x in checkin.metrics],
        "value": [float(x.value) if x.usable and x.value is not None else None for x in checkin.metrics],
        "unit": [x.unit for x in checkin.metrics],
        "status": [x.status for x in checkin.metrics],
        "n": [x.n for x in checkin.metrics],
        # why the record is not in its variant's headline value (NULL: it is), the one rule
        "excluded": [excluded_why(x, checkin.run(x.run)) for x in checkin.metrics],
    }
    verdicts: dict[str, list[Any]] = {k: [] for k in ("checkin_key", "adjudication_id", "time", "claim_id", "verdict",
                                                      "candidate", "incumbent", "regime", "reasons")}
    adj = checkin.adjudication
    for v in (adj.verdicts if adj is not None else ()):
        assert adj is not None
        for col, value in (("checkin_key", key), ("adjudication_id", adj.id), ("time", adj.time),
                           ("claim_id", v.claim_id), ("verdict", v.verdict), ("candidate", v.candidate),
                           ("incumbent", v.incumbent), ("regime", regime_text(v.regime)),
                           ("reasons", json.dumps(list(v.reasons)))):
            verdicts[col].append(value)
    return CheckinRows(checkins=checkins, runs=runs, params=params, metrics=metrics, verdicts=verdicts)


def folder_key(root: Path, folder: Path) -> str:
    """A check-in's key in the store: its folder relative to the output root, ``/``-separated."""
    return Path(folder).absolute().relative_to(Path(root).absolute()).as_posix()
