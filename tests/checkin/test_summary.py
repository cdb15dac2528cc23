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


def test_a_long_variant_name_is_shortened_and_listed_once_bounded() -> None:
    """A 250,000-character variant name (from a log's metadata or file name) printed the table's
    rows, footer and notes 250,000 characters wide. Its cell is shortened as the report's tables
    shorten it (start ... end, 32 characters) and the name listed once below up to 300
    characters with its length (runs.json keeps it whole); a short name is left alone."""
    long_name = "v" * 250_000 + "END"
    r1, m1 = _records("incumbent", [0.17, 0.18])
    r2, m2 = _records(long_name, [0.15, None])
    table = summary_table(r1 + r2, m1 + m2, ["pe_p99"], "incumbent")
    lines = table.splitlines()
    assert max(map(len, lines)) < 600, max(map(len, lines))
    short = "v" * 24 + "\u2026" + "vvvvEND"  # 32 characters: 24 of the start, 7 of the end
    assert any(line.startswith(f"  {short} ") for line in lines[2:4]), lines[:4]
    assert f"  run {short[:20]}" in table and f"({short}): no value: pe_p99" in table  # the note's run and variant
    listed = lines[lines.index("names shortened above, in full:") + 1:]
    assert f"  {short}: {'v' * 300}\u2026 [250,003 characters in all; the check-in's JSON files hold it whole]" in listed
    assert len(listed) == 2  # the variant and its run's id (the run left out), each once
    assert "incumbent" in lines[2] and "names shortened" not in summary_table(r1, m1, ["pe_p99"], "incumbent")


def test_two_long_names_that_shorten_alike_are_told_apart() -> None:
    """Two variants of a sweep differing in the middle of their names
    (``..._gain_0p5_targeting_on`` / ``..._gain_0p7_...``) both shortened to
    ``floor_0p010_damping_1em3…ting_on``: two rows the reader could not tell apart, and twice the
    same short form in the list of names in full. Each keeps the stretch where they differ."""
    a, b = "floor_0p010_damping_1em3_gain_0p5_targeting_on", "floor_0p010_damping_1em3_gain_0p7_targeting_on"
    r1, m1 = _records("incumbent", [0.17, 0.18])
    r2, m2 = _records(a, [0.15, 0.16])
    r3, m3 = _records(b, [0.14, 0.13])
    lines = summary_table(r1 + r2 + r3, m1 + m2 + m3, ["pe_p99"], "incumbent").splitlines()
    rows = [line.split()[0] for line in lines[3:5]]
    assert rows == ["floor_0p01\u2026ain_0p5_targeting_on", "floor_0p01\u2026ain_0p7_targeting_on"], rows
    listed = lines[lines.index("names shortened above, in full:") + 1:]
    assert listed == [f"  {rows[0]}: {a}", f"  {rows[1]}: {b}"]
