"""The terminal table: each value with the half-width of its 95 % t-interval (scipy's), one run
as one run, a value resting on fewer runs than its variant has says on how many."""
from __future__ import annotations

from scipy import stats

from analysis.checkin.orchestrator.summary import summary_table
from analysis.contract.records import MetricRecord, RunRecord


def _records(variant: str, values: list[float | None]) -> tuple[list[RunRecord], list[MetricRecord]]:
    runs, recs = [], []
    for seed, v in enumerate(values):
        run = f"{variant}_s{seed}"
        runs.append(RunRecord(run=run, variant=variant, seed=seed, regime={}, params={}, mission_id=None, log=f"{run}.mcap",
                              sha256=None, status="ok"))
        recs.append(MetricRecord(run=run, variant=variant, seed=seed, regime={}, metric="pe_p99", value=v, unit="m",
                                 reducer="p99", params={}, signal="pe", window="w", n=100, n_nonfinite=0,
                                 status="ok" if v is not None else "window empty"))
    return runs, recs


def test_values_show_their_spread_and_what_they_rest_on() -> None:
    inc = [0.178, 0.181, 0.175, 0.179, 0.176]
    r1, m1 = _records("incumbent", inc)
    r2, m2 = _records("gentle", [0.15])
    r3, m3 = _records("damping", [0.17, 0.18, None, 0.175, 0.172])
    table = summary_table(r1 + r2 + r3, m1 + m2 + m3, ["pe_p99"], "incumbent")
    rows = {line.split()[1] if line.startswith("*") else line.split()[0]: line for line in table.splitlines()[2:5]}
    ci = stats.ttest_1samp(inc, 0).confidence_interval(0.95)
    assert f"{sum(inc) / 5:.4g} ±{(ci.high - ci.low) / 2:.2g}" in rows["incumbent"]
    assert rows["gentle"].rstrip().endswith("0.15")  # one run: no interval
    assert "(4/5)" in rows["damping"]  # four of its five runs have a value: the headline's mark
    assert "± the half-width of the 95 % t-interval" in table
    assert table.splitlines()[-1] == "  run damping_s2 (damping): no value: pe_p99"
