"""A loaded check-in built in memory (no files): the adjudication tests' fixture."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from analysis.contract.folder import Checkin
from analysis.contract.records import CacheUse, FileRef, Manifest, MetricRecord, RunRecord, WitnessSummary

WITNESS = WitnessSummary(n=5000, max_dev={}, tolerance={}, flagged=(), collapse_together=False, rank_correlation=None)
#: variant -> its runs: (seed, targeting, {metric: value})
Runs = Mapping[str, Sequence[tuple[object, str, Mapping[str, float]]]]


def checkin(runs: Runs, *, incumbent: str = "inc", unit: str = "m") -> Checkin:
    """``runs`` as a loaded check-in: every run ``ok`` with an agreeing witness check, every
    record 5000 samples, the regime key ``targeting``."""
    run_records, metrics = [], []
    for variant, items in runs.items():
        for k, (seed, targeting, values) in enumerate(items):
            run = f"{variant}-{k}"
            regime = {"targeting": targeting}
            run_records.append(RunRecord(run=run, variant=variant, seed=seed, regime=regime, params={}, mission_id=None,
                                         log=f"{run}.mcap", sha256=None, status="ok", witness_check=WITNESS))
            metrics += [MetricRecord(run=run, variant=variant, seed=seed, regime=regime, metric=m, value=v, unit=unit,
                                     reducer="p99", params={}, signal=m, window="w", n=5000, n_nonfinite=0, status="ok")
                        for m, v in values.items()]
    manifest = Manifest(checkin_id="checkin_PM0101", experiment="x", title="x", incumbent=incumbent,
                        regime_keys=("targeting",), template=FileRef("t.yaml", ""), claims_file=None, logs=(), figures=(),
                        summary_metrics=(), witness_check=True, date="2026-12-16", cache=CacheUse(0, 2), started="",
                        finished="", tool_version="0", git_commit="x")
    return Checkin(path=Path("/nonexistent"), manifest=manifest, metrics=tuple(metrics), runs=tuple(run_records), figures=())
