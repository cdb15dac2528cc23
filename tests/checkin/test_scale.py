"""A small Monte-Carlo campaign (3 variants x 4 seeds) checked in on a dask LocalCluster.

The cluster's check-in must give exactly the records of the in-process one, every run must
carry its own seed (from the log's metadata, matching the file name), the seeds must really be
different flights (a metric differs between seeds of one variant), and one metric per run is
recomputed here from an independent decode (mcap-ros2-support + numpy).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from analysis.checkin.orchestrator import run_checkin
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.resources import DEMO_TEMPLATE

VARIANTS = ["incumbent", "low_onset", "incumbent_off"]
SEEDS = 4


@pytest.fixture(scope="module")
def mc_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mc_campaign")
    simulate_campaign(DEFAULT_CAMPAIGN, out, duration=20.0, rate=10.0, seeds=SEEDS, variants=VARIANTS, jobs=2,
                      progress=False)
    return out


def _s_min_j_min(path: Path) -> float:
    """min of /breve/witness s_min_j over the operational phase (phase held from its last message)."""
    t, s = [], []
    for m in read_ros2_messages(str(path), topics=["/breve/witness"]):
        t.append(m.log_time_ns)
        s.append(m.ros_msg.s_min_j)
    pt, ph = [], []
    for m in read_ros2_messages(str(path), topics=["/breve/mission/phase"]):
        pt.append(m.log_time_ns)
        ph.append(m.ros_msg.phase)
    order = np.argsort(pt, kind="stable")
    pt, ph = np.asarray(pt)[order], np.asarray(ph)[order]
    idx = np.searchsorted(pt, np.asarray(t), side="right") - 1
    phase = np.where(idx >= 0, ph[np.clip(idx, 0, None)], -1)
    return float(np.asarray(s)[phase == 1].min())


def _by_run(records) -> dict[tuple[str, str], float | None]:
    return {(r.run, r.metric): r.value for r in records}


@pytest.mark.heavy
def test_monte_carlo_campaign_on_a_local_cluster(mc_logs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from dask.distributed import LocalCluster

    local = run_checkin(DEMO_TEMPLATE, logs=mc_logs, out=tmp_path / "local", cache_dir=False, jobs=1, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        # the workers started in another folder: relative paths given here must still reach them
        monkeypatch.chdir(mc_logs.parent)
        dist = run_checkin(DEMO_TEMPLATE, logs=Path(mc_logs.name), out=tmp_path / "dask", cache_dir=tmp_path / "cache",
                           scheduler=cluster.scheduler_address, progress=False)
    assert all(not Path(r.log).is_absolute() for r in dist.runs)  # reported as given

    assert len(dist.runs) == len(VARIANTS) * SEEDS
    assert all(r.status == "ok" for r in dist.runs), [r.reasons for r in dist.runs]
    assert _by_run(dist.records) == _by_run(local.records)  # same numbers, bit for bit
    assert [r.run for r in dist.runs] == [r.run for r in local.runs]  # same (file) order

    # every run carries its own seed, taken from the log and matching the file it came from
    pairs = {(r.variant, r.seed) for r in dist.runs}
    assert pairs == {(v, s) for v in VARIANTS for s in range(SEEDS)}
    assert len({r.run for r in dist.runs}) == len(dist.runs)
    for r in dist.runs:
        m = re.fullmatch(r"(.+)_s(\d+)", Path(r.log).stem)
        assert m and (m.group(1), int(m.group(2))) == (r.variant, r.seed)
    for rec in dist.records:  # records carry the seed of their run
        run = next(r for r in dist.runs if r.run == rec.run)
        assert rec.seed == run.seed

    # the seeds are different flights: one variant's pe_p99 is not the same number four times
    for v in VARIANTS:
        pe = [rec.value for rec in dist.records if rec.variant == v and rec.metric == "pe_p99"]
        assert len(pe) == SEEDS and len(set(pe)) == SEEDS, (v, pe)

    # and each run's number is the one an independent decode gives
    values = _by_run(dist.records)
    for r in dist.runs:
        assert values[(r.run, "s_min_J_min")] == pytest.approx(_s_min_j_min(Path(r.log)), rel=1e-12)


LETHAL = "low_onset_s2"


class _LethalLog:
    """Worker plugin: the worker process dies (os._exit) when asked to check in LETHAL."""

    name = "lethal-log"

    def setup(self, worker) -> None:
        import os

        from analysis.checkin import runwork

        real = runwork.process_run

        def process_run(log_path, *a, **kw):
            if Path(log_path).stem == LETHAL:
                os._exit(17)
            return real(log_path, *a, **kw)

        runwork.process_run = process_run


@pytest.mark.heavy
def test_a_log_that_kills_its_workers_fails_alone(mc_logs: Path, tmp_path: Path) -> None:
    import sys

    import cloudpickle
    import dask
    from dask.distributed import Client, LocalCluster
    from distributed.diagnostics.plugin import WorkerPlugin

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    plugin = type("LethalLog", (_LethalLog, WorkerPlugin), {})()
    local = run_checkin(DEMO_TEMPLATE, logs=mc_logs, out=tmp_path / "local", cache_dir=False, jobs=1, progress=False)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:  # closed before the check-in opens its own client
            client.register_plugin(plugin)  # kept by the scheduler: set up again on every restarted worker
        dist = run_checkin(DEMO_TEMPLATE, logs=mc_logs, out=tmp_path / "dask", cache_dir=False,
                           scheduler=cluster.scheduler_address, progress=False)

    status = {Path(r.log).stem: r.status for r in dist.runs}
    assert status.pop(LETHAL) == "failed" and set(status.values()) == {"ok"}
    (dead,) = [r for r in dist.runs if r.status == "failed"]
    assert "KilledWorker" in dead.reasons[0] and "\n" not in dead.reasons[0]
    lethal_records = [rec for rec in dist.records if rec.run == dead.run]
    assert lethal_records and all(rec.value is None for rec in lethal_records)
    want = {k: v for k, v in _by_run(local.records).items() if not k[0].startswith("demo-low_onset-s2")}
    got = {k: v for k, v in _by_run(dist.records).items() if k[0] != dead.run}
    assert got == want  # every other run is checked in, unchanged
    assert (dist.checkin_dir / "runs.json").is_file()


_REAL_PROCESS_RUN = None


def _lethal_process_run(log_path, *a, **kw):
    """Module-level (picklable by reference into a forked pool worker): dies on LETHAL."""
    import os

    if Path(log_path).stem == LETHAL:
        os._exit(17)
    return _REAL_PROCESS_RUN(log_path, *a, **kw)


def test_a_killed_local_worker_fails_its_run_alone_and_the_others_check_in(
        mc_logs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """The executors' one retry policy on a local pool: the pool breaks when LETHAL kills its
    worker; the runs not finished are tried again one per process, so LETHAL dies alone and is
    checked in as failed while every other run is checked in with the numbers of a clean
    in-process check-in."""
    from analysis.checkin import runwork

    global _REAL_PROCESS_RUN
    clean = run_checkin(DEMO_TEMPLATE, logs=mc_logs, out=tmp_path / "clean", cache_dir=False, jobs=1, progress=False)
    _REAL_PROCESS_RUN = runwork.process_run
    monkeypatch.setattr(runwork, "process_run", _lethal_process_run)  # the pool forks after this
    cache = tmp_path / "cache"
    res = run_checkin(DEMO_TEMPLATE, logs=mc_logs, out=tmp_path / "c", cache_dir=cache, jobs=2, progress=False)
    err = capsys.readouterr().err
    assert "a worker process died" in err and "each in a process of its own" in err
    status = {Path(r.log).stem: r for r in res.runs}
    dead = status.pop(LETHAL)
    assert dead.status == "failed" and "worker died in each of 2 tries" in dead.reasons[0]
    assert all(r.status == "ok" for r in status.values())
    want = {k: v for k, v in _by_run(clean.records).items() if not k[0].startswith("demo-low_onset-s2")}
    assert {k: v for k, v in _by_run(res.records).items() if k[0] != dead.run} == want
    assert len(list((cache / "results").glob("*.json"))) == 11  # a failed run is not cached: tried again next time
