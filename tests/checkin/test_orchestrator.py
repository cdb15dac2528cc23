"""The Orchestrator end to end on a short demo campaign, checked against an independent decode.

The reference numbers are computed here with mcap-ros2-support (one message at a time) and
plain numpy, not with the check-in's own ingest, signals or reducers.
"""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap_ros2.reader import read_ros2_messages

from analysis.checkin.orchestrator import run_checkin
from analysis.checkin.orchestrator.summary import summary_table
from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.contract.records import QUANTILE_LEVELS, SCHEMA_VERSION
from analysis.plots.distribution import ecdf
from analysis.resources import DEMO_TEMPLATE


def _decode(path: Path, topic: str, fields: list[str]) -> dict[str, np.ndarray]:
    t, cols = [], {f: [] for f in fields}
    for m in read_ros2_messages(str(path), topics=[topic]):
        t.append(m.log_time_ns)
        for f in fields:
            cols[f].append(getattr(m.ros_msg, f))
    return {"t": np.asarray(t, dtype=np.int64), **{f: np.asarray(v) for f, v in cols.items()}}


def _reference_metrics(path: Path) -> dict[str, float]:
    """pe_p99, pe_median, s_min_J_min, s_min_J_frac_below, reach_p99, coverage by hand."""
    ee = _decode(path, "/breve/ee", ["position", "position_ref", "reach", "target_in_fov"])
    wit = _decode(path, "/breve/witness", ["s_min_j"])
    state = _decode(path, "/breve/state", ["q"])
    ph = _decode(path, "/breve/mission/phase", ["phase"])
    clock = state["t"]
    assert np.array_equal(ee["t"], clock) and np.array_equal(wit["t"], clock)  # same-rate topics
    # phase held from its last message at or before each clock time ("previous")
    idx = np.searchsorted(ph["t"], clock, side="right") - 1
    phase = np.where(idx >= 0, ph["phase"][np.clip(idx, 0, None)], -1)
    op = phase == 1
    pe = np.linalg.norm(ee["position"] - ee["position_ref"], axis=1)[op]
    s = wit["s_min_j"][op]
    return {
        "pe_p99": float(np.percentile(pe, 99)),
        "pe_median": float(np.median(pe)),
        "s_min_J_min": float(s.min()),
        "s_min_J_frac_below": float(np.mean(s < 0.025)),
        "reach_p99": float(np.percentile(ee["reach"][op], 99)),
        "coverage": float(np.mean(ee["target_in_fov"][op].astype(bool))),
    }


@pytest.fixture(scope="module")
def checkin(demo_logs: Path, tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("checkin")
    result = run_checkin(DEMO_TEMPLATE, logs=demo_logs, out=root / "c1", cache_dir=root / "cache",
                         jobs=2, progress=False)
    return root, result


def _value(records, variant: str, metric: str) -> float | None:
    (rec,) = [r for r in records if r.variant == variant and r.metric == metric]
    return rec.value


def test_metrics_equal_an_independent_decode(checkin, demo_logs: Path) -> None:
    _, result = checkin
    for variant in ("incumbent", "low_onset", "incumbent_off"):
        ref = _reference_metrics(demo_logs / f"{variant}.mcap")
        for metric, want in ref.items():
            assert _value(result.records, variant, metric) == pytest.approx(want, rel=1e-12, abs=1e-15), (variant, metric)


def test_check_in_folder_holds_the_contract(checkin, demo_logs: Path) -> None:
    _, result = checkin
    folder = result.checkin_dir
    doc = json.loads((folder / "metrics.json").read_text())
    assert doc["schema_version"] == SCHEMA_VERSION == 4 and doc["regime_keys"] == ["targeting"]
    records = doc["records"]
    assert records == [r.to_dict() for r in result.records]
    for rec in records:
        assert {"run", "variant", "regime", "metric", "value", "unit", "reducer", "params"} <= rec.keys()
        assert "targeting" not in rec and set(rec["regime"]) == {"targeting"}
    # a metric carries its reducer's parameters: the floor is in the record, not only in the template
    (frac,) = {json.dumps(r["params"]) for r in records if r["metric"] == "s_min_J_frac_below"}
    assert json.loads(frac) == {"floor": 0.025}
    runs = {r["variant"] for r in records}
    assert len(runs) == 9 and "incumbent" in runs and "low_onset_off" in runs
    csv = pd.read_csv(folder / "metrics.csv")
    parquet = pd.read_parquet(folder / "metrics.parquet")
    assert len(csv) == len(parquet) == len(records)
    js = pd.DataFrame.from_records(records)
    np.testing.assert_allclose(parquet["value"].to_numpy(float), js["value"].to_numpy(float), equal_nan=True)
    # the regime is one column per key, next to the seed
    assert list(csv.columns[:4]) == ["run", "variant", "seed", "targeting"] and set(csv["targeting"]) == {"on", "off"}
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["template"]["sha256"] == hashlib.sha256(DEMO_TEMPLATE.read_bytes()).hexdigest()
    for entry in manifest["logs"]:
        assert entry["sha256"] == hashlib.sha256(Path(entry["path"]).read_bytes()).hexdigest()
    assert len(manifest["logs"]) == 9
    assert {"tool_version", "git_commit", "started", "finished"} <= manifest.keys()
    assert (folder / "template.yaml").read_bytes() == DEMO_TEMPLATE.read_bytes()
    for fig in manifest["figures"]:
        pdf = folder / fig["pdf"]
        assert pdf.read_bytes()[:4] == b"%PDF" and fig["sha256_pdf"] == hashlib.sha256(pdf.read_bytes()).hexdigest()
        if fig["png"] is None:  # a zoom or the first page's copy: the report's only
            assert fig["sha256_png"] is None and (fig["zoom_of"] or fig["headline"])
            continue
        png = folder / fig["png"]
        assert png.read_bytes()[:4] == b"\x89PNG"
        assert fig["sha256_png"] == hashlib.sha256(png.read_bytes()).hexdigest()
    assert {f["name"] for f in manifest["figures"]} >= {"com_position_error", "com_velocity_error", "s_min_G"}
    assert units(records)["pe_p99"] == "m" and units(records)["s_min_J_frac_below"] == "1"


def test_distributions_sketch_what_the_metrics_reduce(checkin) -> None:
    """distributions.json: per run, each metric's signal in its window as quantiles; the
    extremes and the percentiles a metric computes sit on the sketch's levels."""
    _, result = checkin
    loaded = load_checkin(result.checkin_dir)
    levels = list(loaded.levels)
    assert levels == list(QUANTILE_LEVELS) and 0.99 in levels and 0.5 in levels
    by_run = {(r.run, r.metric): r.value for r in result.records}
    for run in result.runs:
        pe = loaded.distribution(run.variant, "pe", "operational", [run.run])
        (sketch,) = pe
        assert sketch.unit == "m" and sketch.n == next(r.n for r in result.records if r.run == run.run and r.metric == "pe_p99")
        q = dict(zip(levels, sketch.quantiles, strict=True))
        assert q[0.99] == pytest.approx(by_run[(run.run, "pe_p99")], rel=1e-6)
        assert q[0.5] == pytest.approx(by_run[(run.run, "pe_median")], rel=1e-6)
        assert q[1.0] == pytest.approx(by_run[(run.run, "pe_max")], rel=1e-6)
        (s_min,) = loaded.distribution(run.variant, "s_min_J", "operational", [run.run])
        assert s_min.quantiles[0] == pytest.approx(by_run[(run.run, "s_min_J_min")], rel=1e-6)
        # the fraction below the floor read off the ECDF drawn from the sketch: within a level
        frac = float(ecdf(levels, s_min.quantiles, np.asarray([0.025]))[0])
        assert frac == pytest.approx(by_run[(run.run, "s_min_J_frac_below")], abs=0.011)
    # small: about a hundred numbers per run, signal and window (the demo's 14 pairs: < 25 kB a run)
    assert (result.checkin_dir / "distributions.json").stat().st_size / len(result.runs) < 25_000


def units(records: list[dict]) -> dict[str, str]:
    return {r["metric"]: r["unit"] for r in records}


def test_witnesses_agree_with_the_physics_and_collapse_together(checkin) -> None:
    _, result = checkin
    runs = {r.variant: r for r in result.runs}
    for variant in ("incumbent", "low_onset"):
        wc = runs[variant].witness_check
        assert wc is not None and wc.flagged == (), wc
        assert wc.max_dev["s_min_J"] < 1e-6 and wc.max_dev["p_c"] < 1e-6
    # the low onset flies into the reach singularity; the incumbent stays clear of it
    assert runs["low_onset"].witness_check.collapse_together is True
    assert runs["incumbent"].witness_check.collapse_together is False


def test_second_run_reuses_cached_results(checkin, demo_logs: Path, capsys) -> None:
    root, first = checkin
    again = run_checkin(DEMO_TEMPLATE, logs=demo_logs, out=root / "c2", cache_dir=root / "cache", progress=False)
    assert again.cache_hits == 9
    assert "9 of 9 runs unchanged" in capsys.readouterr().err
    def key(r):
        return (r.run, r.metric)

    assert sorted(again.records, key=key) == sorted(first.records, key=key)


def test_reference_decoder_pipeline_gives_the_same_metrics(checkin, demo_logs: Path, tmp_path: Path) -> None:
    _, fast = checkin
    sub = tmp_path / "logs"
    sub.mkdir()
    for v in ("incumbent", "low_onset"):
        shutil.copy(demo_logs / f"{v}.mcap", sub)
    ref = run_checkin(DEMO_TEMPLATE, logs=sub, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False,
                      decoder="mcap-ros2")
    for rec in ref.records:
        if rec.reducer == "witness":
            continue
        assert rec.value == pytest.approx(_value(fast.records, rec.variant, rec.metric), rel=1e-12), rec.metric


def test_dask_local_cluster_gives_the_same_metrics(checkin, demo_logs: Path, tmp_path: Path) -> None:
    from dask.distributed import LocalCluster

    _, local = checkin
    sub = tmp_path / "logs"
    sub.mkdir()
    for v in ("incumbent", "low_onset", "low_onset_off"):
        shutil.copy(demo_logs / f"{v}.mcap", sub)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        res = run_checkin(DEMO_TEMPLATE, logs=sub, out=tmp_path / "c", cache_dir=False,
                          scheduler=cluster.scheduler_address, progress=False)
    assert len(res.runs) == 3
    for rec in res.records:
        assert rec.value == _value(local.records, rec.variant, rec.metric), rec.metric


def test_bad_runs_are_marked_and_the_others_complete(demo_logs: Path, tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(demo_logs / "incumbent.mcap", logs)
    data = (demo_logs / "low_onset.mcap").read_bytes()
    (logs / "low_onset.mcap").write_bytes(data[: len(data) * 2 // 3])  # a recorder that crashed
    (logs / "junk.mcap").write_bytes(b"not an mcap file at all")
    res = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False)
    status = {Path(r.log).name: r for r in res.runs}
    assert status["incumbent.mcap"].status == "ok"
    assert status["junk.mcap"].status == "failed" and "junk.mcap" in status["junk.mcap"].reasons[0]
    assert status["low_onset.mcap"].status == "damaged"
    assert any("damaged log" in r for r in status["low_onset.mcap"].reasons)
    assert all(r.value is None for r in res.records if r.run == status["junk.mcap"].run)
    assert _value(res.records, "incumbent", "pe_p99") is not None
    table = summary_table(res.runs, res.records, res.manifest.summary_metrics, res.manifest.incumbent)
    assert "* incumbent" in table and "[failed]" in table and "[damaged]" in table


def test_template_errors_are_one_line_without_traceback(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "t.yaml"
    text = DEMO_TEMPLATE.read_text().replace("{reducer: p99, signal: pe,", "{reducer: p999, signal: pe,", 1)
    bad.write_text(text)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "p999" in ln)
    code = cli_main(["run", str(bad), "--logs", str(tmp_path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith(f"checkin run: error: {bad}:{line}: metrics.pe_p99.reducer:")
    assert "p999" in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_empty_logs_folder_is_a_clear_error(tmp_path: Path, capsys) -> None:
    code = cli_main(["run", "--logs", str(tmp_path), "--out", str(tmp_path / "o")])
    assert code == 2
    assert f"--logs {tmp_path}: no files matching '*.mcap'" in capsys.readouterr().err


def _messages_in_chunk(path: Path, offset: int) -> int:
    """Messages inside the chunk at ``offset``, counted with mcap's stream reader."""
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(path, "rb") as fh:
        fh.seek(offset)
        (chunk,) = [r for r, _ in zip(StreamReader(fh, skip_magic=True, emit_chunks=True).records, range(1), strict=False)]
    assert isinstance(chunk, Chunk)
    return sum(isinstance(r, Message) for r in breakup_chunk(chunk))


def test_a_bad_chunk_behind_an_intact_summary_marks_the_run_damaged(demo_logs: Path, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    logs = tmp_path / "logs"
    logs.mkdir()
    src = demo_logs / "low_onset.mcap"
    with open(src, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    mid = chunks[len(chunks) // 2]
    data = bytearray(src.read_bytes())
    data[mid.chunk_start_offset + mid.chunk_length // 2] ^= 0xFF  # inside the compressed records: CRC fails
    (logs / "low_onset.mcap").write_bytes(bytes(data))
    shutil.copy(demo_logs / "incumbent.mcap", logs)  # a check-in needs its incumbent
    res = run_checkin(DEMO_TEMPLATE, logs=logs, out=tmp_path / "c", cache_dir=False, jobs=1, progress=False)
    (run,) = [r for r in res.runs if r.variant == "low_onset"]
    assert run.status == "damaged"
    lost = sum(d.count or 0 for d in run.damage)
    assert lost == _messages_in_chunk(src, mid.chunk_start_offset)
    assert f"{lost} messages lost" in " ".join(run.reasons)
    assert _value(res.records, "low_onset", "pe_median") is not None  # the rest still counts
