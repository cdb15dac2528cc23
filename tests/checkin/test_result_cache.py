"""The result cache is keyed by what a run reads, not by the template file's bytes.

Editing a claim, a figure's title or a comment changes the template's sha256 but nothing a run
computes: every run's result is reused (and the numbers are those of a fresh computation).
Editing what a run reads (a metric's floor, a signal, the alignment) recomputes every run.
"""
from __future__ import annotations

import base64
from dataclasses import replace
from pathlib import Path

import numpy as np
import orjson
import pytest

from analysis.checkin.orchestrator import run_checkin
from analysis.checkin.orchestrator.caches import CacheEntryError, ResultCache
from analysis.checkin.runwork import process_run
from analysis.plots.envelope import Envelope
from analysis.resources import DEMO_TEMPLATE


def _variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> Path:
    text = DEMO_TEMPLATE.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def _values(result) -> dict[tuple[str, str], float | None]:
    return {(r.run, r.metric): r.value for r in result.records}


def test_edits_that_no_run_reads_reuse_every_result(two_logs: Path, tmp_path: Path, capsys) -> None:
    cache = tmp_path / "cache"
    first = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c0", cache_dir=cache, jobs=1, progress=False)
    assert first.cache_hits == 0
    harmless = _variant(
        tmp_path, "harmless",
        ("# The nightly check-in of the demo inspection mission", "# an edited comment\n# The nightly check-in of"),
        ("{metric: s_min_J_frac_below, op: \"<=\", value: 0.05}", "{metric: s_min_J_frac_below, op: \"<=\", value: 0.04}"),
        ('title: "Demo inspection pass: nightly check-in"', 'title: "Renamed"'),
        ('title: "COM position error |p_c - p_c_ref| (system centre of mass, base + arm)"', 'title: "another figure title"'),
    )
    again = run_checkin(harmless, logs=two_logs, out=tmp_path / "c1", cache_dir=cache, jobs=1, progress=False)
    assert again.cache_hits == 2
    assert "2 of 2 runs unchanged" in capsys.readouterr().err
    assert _values(again) == _values(first)
    assert again.manifest.template.sha256 != first.manifest.template.sha256  # the provenance names the new bytes


def test_edits_that_a_run_reads_recompute_every_result(two_logs: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    first = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c0", cache_dir=cache, jobs=1, progress=False)
    floor = _variant(tmp_path, "floor", ("window: operational, floor: 0.025,", "window: operational, floor: 0.005,"))
    second = run_checkin(floor, logs=two_logs, out=tmp_path / "c1", cache_dir=cache, jobs=1, progress=False)
    assert second.cache_hits == 0
    changed = {k for k, v in _values(second).items() if _values(first)[k] != v}
    assert changed and all(metric == "s_min_J_frac_below" for _, metric in changed)
    (rec,) = {r.params["floor"] for r in second.records if r.metric == "s_min_J_frac_below"}
    assert rec == 0.005


def test_an_entry_reads_back_exactly_and_a_malformed_one_is_a_miss(two_logs: Path, tmp_path: Path) -> None:
    """A cached run equals the computed one to the bit (traces with NaN gaps included); its traces
    decode when first drawn; an entry whose traces are not what was written recomputes the run."""
    result = process_run(str(two_logs / "low_onset.mcap"), template_path=str(DEMO_TEMPLATE))
    name = next(iter(result.series))
    gap = result.series[name]
    y = gap.y.copy()
    y[3] = np.nan
    result = replace(result, series={**result.series, name: Envelope(gap.t_s, y, gap.lo, gap.hi)})
    store = ResultCache(tmp_path / "cache")
    store.put("k", result)
    back = store.get("k")
    assert back is not None and back.records == result.records and back.run == result.run
    assert back.distributions == result.distributions and back.spans == result.spans
    assert back.series._decoded == {}  # nothing decoded before a figure asks
    for k, e in result.series.items():
        for part in ("t_s", "y", "lo", "hi"):
            assert np.array_equal(getattr(back.series[k], part), getattr(e, part), equal_nan=True)
    assert np.isnan(back.series[name].y[3])
    entry = tmp_path / "cache" / "results" / "k.json"
    raw = orjson.loads(entry.read_bytes())
    assert store.get("other key") is None  # another key's file
    for bad in ({**raw, "series": {name: {"t_s": "AAAA"}}},  # a part missing
                {**raw, "series": {name: {**raw["series"][name], "y": 3}}},  # not base64 text
                {**raw, "series": []}):  # not a mapping
        entry.write_bytes(orjson.dumps(bad))
        assert store.get("k") is None
    short = {**raw["series"][name], "y": base64.b64encode(np.zeros(2).tobytes()).decode()}
    entry.write_bytes(orjson.dumps({**raw, "series": {name: short}}))
    assert store.get("k") is None  # arrays of different lengths, from the text's lengths alone
    y_text = raw["series"][name]["y"]
    entry.write_bytes(orjson.dumps({**raw, "series": {name: {**raw["series"][name], "y": "!" + y_text[1:]}}}))
    damaged = store.get("k")
    assert damaged is not None  # read as whole: the text is decoded only when drawn...
    with pytest.raises(CacheEntryError, match=r"k\.json: damaged result cache entry .*--no-cache"):
        damaged.series[name]  # ...and is then one clear error naming the entry
