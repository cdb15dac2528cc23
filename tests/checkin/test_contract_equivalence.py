"""The typed check-in contract changed how records are written, not what they say.

``tests/data/demo_metrics_pre_contract_25hz.json`` is the metrics.json of the demo check-in
(the campaign of the time at 25 Hz, seed 0) written by the code before the contract (commit
31a1f84), with the sha256 of every log it read. A fresh check-in of the same campaign must give
the same records, value for value: exactly when the logs are byte-identical, to 1e-9 when the
simulator wrote them differently (e.g. a faster simulator, whose own tests bound the
trajectories). That campaign is ``tests/data/demo_campaign_v1.yaml``: the shipped demo mission
has changed since (issue 22), the simulator and the template's metrics have not.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from analysis.checkin.orchestrator import run_checkin
from analysis.resources import DEMO_TEMPLATE

DATA = Path(__file__).resolve().parents[1] / "data"
#: fields a pre-contract record had, besides ``targeting`` (now ``regime``)
SHARED = ("run", "variant", "seed", "metric", "unit", "reducer", "signal", "window", "n", "n_nonfinite", "status")


def _compare(demo_logs: Path, reference: Path, out: Path) -> None:
    ref = json.loads(reference.read_text())
    result = run_checkin(DEMO_TEMPLATE, logs=demo_logs, out=out, cache_dir=False, jobs=2, progress=False)
    same_bytes = all(hashlib.sha256((demo_logs / f"{v}.mcap").read_bytes()).hexdigest() == sha
                     for v, sha in ref["logs"].items())
    old = {(r["run"], r["metric"]): r for r in ref["records"]}
    new = {(r.run, r.metric): r for r in result.records}
    assert set(new) == set(old)
    for key, was in old.items():
        now = new[key]
        assert {f: getattr(now, f) for f in SHARED} == {f: was[f] for f in SHARED}, key
        assert dict(now.regime) == {"targeting": was["targeting"]}, key
        if was["value"] is None or same_bytes:
            assert now.value == was["value"], key
        else:
            assert now.value == pytest.approx(was["value"], rel=1e-9, abs=1e-12), key
    # what the old records lacked: the reducer's parameters
    floors = {r.params.get("floor") for r in result.records if r.reducer in ("frac_below", "longest_below_s")}
    assert floors == {0.025}


CAMPAIGN_V1 = DATA / "demo_campaign_v1.yaml"


def test_demo_metrics_equal_those_written_before_the_contract(tmp_path: Path) -> None:
    from analysis.demo.campaign import simulate_campaign

    simulate_campaign(CAMPAIGN_V1, tmp_path / "logs", rate=25.0, jobs=2, progress=False)
    _compare(tmp_path / "logs", DATA / "demo_metrics_pre_contract_25hz.json", tmp_path / "c")


@pytest.mark.heavy
def test_default_demo_metrics_equal_those_written_before_the_contract(tmp_path: Path) -> None:
    """That campaign at its own rate (50 Hz)."""
    from analysis.demo.campaign import simulate_campaign

    simulate_campaign(CAMPAIGN_V1, tmp_path / "logs", jobs=2, progress=False)
    _compare(tmp_path / "logs", DATA / "demo_metrics_pre_contract_50hz.json", tmp_path / "c")
