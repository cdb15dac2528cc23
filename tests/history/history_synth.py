"""Check-in folders written straight through the contract's documents (no logs, no simulation),
for the history's tests and its benchmark: any number of nights, variants, runs and metrics."""
from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from datetime import date, datetime
from pathlib import Path

from analysis.contract.folder import distributions_document, metrics_document, runs_document
from analysis.contract.layout import CheckinPaths, clock_slot, run_dir
from analysis.contract.records import CacheUse, FileRef, LogEntry, Manifest, MetricRecord, RunRecord

#: runs of a variant: each run a mapping metric -> value (None: no usable value)
Runs = Sequence[Mapping[str, float | None]]


def write_checkin(root: Path, night: str, runs: Mapping[str, Runs], *, experiment: str = "exp",
                  params: Mapping[str, Mapping[str, object]] | None = None, code_commit: str = "c0" * 20,
                  template_sha256: str = "t0" * 32, tool_commit: str = "g0" * 20, summary: Sequence[str] | None = None,
                  hour: int = 1, minute: int = 0, partial: bool = False, units: Mapping[str, str] | None = None,
                  template_text: str | None = None) -> Path:
    """One check-in folder of ``night`` (YYYY-MM-DD) in the dated layout under ``root``; returns it."""
    when = datetime.combine(date.fromisoformat(night), datetime.min.time()).replace(hour=hour, minute=minute)
    folder = run_dir(root, when, experiment) / f"checkin_{clock_slot(when)}"
    paths = CheckinPaths(folder)
    folder.mkdir(parents=True, exist_ok=True)
    run_records, metric_records, logs = [], [], []
    metric_names: list[str] = []
    for variant, variant_runs in runs.items():
        for s, values in enumerate(variant_runs):
            run_id = f"{experiment}/{variant}/s{s}"
            run_records.append(RunRecord(run=run_id, variant=variant, seed=s, regime={"mode": "a"},
                                         params=dict((params or {}).get(variant, {})), mission_id="m", log=f"/x/{variant}_{s}.mcap",
                                         sha256=f"{s:064x}", status="ok", samples=100, code_commit=code_commit))
            logs.append(LogEntry(f"/x/{variant}_{s}.mcap", f"{s:064x}", run_id, variant, "ok"))
            for metric, value in values.items():
                if metric not in metric_names:
                    metric_names.append(metric)
                metric_records.append(MetricRecord(run=run_id, variant=variant, seed=s, regime={"mode": "a"},
                                                   metric=metric, value=value, unit=(units or {}).get(metric, "m"),
                                                   reducer="mean", params={}, signal="x", window="whole", n=100,
                                                   n_nonfinite=0, status="ok" if value is not None else "no value"))
    incumbent = next(iter(runs))
    manifest = Manifest(checkin_id=folder.name, experiment=experiment, title=experiment, incumbent=incumbent,
                        regime_keys=("mode",), template=FileRef("checkin.yaml", template_sha256), claims_file=None,
                        logs=tuple(logs), figures=(), summary_metrics=tuple(summary or metric_names), witness_check=False,
                        date=night, cache=CacheUse(0, len(run_records)), started=f"{night}T{hour:02d}:{minute:02d}:00+00:00",
                        finished=f"{night}T{hour:02d}:{minute:02d}:30+00:00", tool_version="0.1.0", git_commit=tool_commit,
                        problems=("a run failed",) if partial else ())
    paths.metrics_json.write_text(json.dumps(metrics_document(metric_records, ["mode"])))
    paths.runs_json.write_text(json.dumps(runs_document(run_records)))
    paths.distributions_json.write_text(json.dumps(distributions_document([])))
    if template_text is not None:
        paths.template_copy.write_text(template_text)
    paths.manifest.write_text(json.dumps(manifest.to_dict()))
    return folder


def demo_template_for(variants: Sequence[str], folder: Path) -> Path:
    """The demo template with only its claims on ``variants`` (a nightly refuses a claim naming
    a variant no run has), written into ``folder``."""
    import yaml

    from analysis.resources import DEMO_TEMPLATE

    data = yaml.safe_load(DEMO_TEMPLATE.read_text())
    incumbent = data["runs"]["incumbent"]
    data["claims"] = [c for c in data["claims"] if {c["candidate"], c.get("incumbent", incumbent)} <= set(variants)]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "checkin.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
