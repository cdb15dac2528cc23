"""`checkin init`: a starter template from the logs, that loads and runs as written, on the
demo's logs, the pick-and-place example's and every rosbag2 test bag (logs nobody here wrote),
and on logs built to hold each finding of issue 23 (the clock, timestamps, joints by name,
quaternions, phases, names, the experiment) and of issue 25 (the starter's own output: built,
checked, then written; names escaped; bounded; runs.path from anywhere in the project).
(The recordings of other projects: test_real_recordings.py.)"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.writer import Writer

from analysis.checkin.signals import evaluate_signals
from analysis.checkin.starter import StarterError, starter_text
from analysis.cli import EXIT_ERROR, EXIT_OK
from analysis.cli import main as cli_main
from analysis.ingest import open_log
from analysis.schema.template import load_template
from analysis.yamlio import MAX_BYTES
from tests.conftest import ROSBAG2
from tests.ros2_std import stamp, write_log

BAGS = sorted(ROSBAG2.rglob("*.mcap")) if ROSBAG2.is_dir() else []
#: declares the message encoding "wrong_format" on purpose: nothing in it decodes
UNDECODABLE = {"wrong_rmw_test_0.mcap"}


def _init_and_run(tmp_path: Path, logs: list[Path], capsys, *extra: str) -> tuple[Path, dict]:
    out = tmp_path / "starter.yaml"
    assert cli_main(["init", *map(str, logs), "--out", str(out), *extra]) == EXIT_OK
    template = load_template(out)  # valid as written
    code = cli_main(["run", str(out), "--out", str(tmp_path / "c"), "--no-cache", "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == EXIT_OK, err[-2000:]
    runs = json.loads((tmp_path / "c" / "runs.json").read_text())["runs"]
    return out, {"template": template, "raw": yaml.safe_load(out.read_text()), "runs": runs}


def _json_log(path: Path, topics: dict[str, list[tuple[int, dict]]]) -> Path:
    """Schemaless JSON channels: topic -> [(log time ns, message)]."""
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("", "", b"")
        for topic, msgs in topics.items():
            cid = w.register_channel(topic, "json", sid)
            for t, m in msgs:
                w.add_message(cid, log_time=t, data=json.dumps(m).encode(), publish_time=t)
        w.finish()
    return path


def _active(raw: dict) -> dict[str, dict]:
    return {k: v for k, v in raw["signals"].items() if "topic" in v}


def _every_signal(text: str) -> dict[str, dict]:
    """Every topic signal of a starter, the commented-out candidates included."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"^  (?:# )?(\w+): (\{topic: .*\})(?:   # .*)?$", line)
        if m:
            out[m.group(1)] = yaml.safe_load(m.group(2))
    return out


# --- the shipped examples and rosbag2's test bags -----------------------------------------

def test_the_demo_logs(demo_logs: Path, tmp_path: Path, capsys) -> None:
    out, got = _init_and_run(tmp_path, sorted(demo_logs.glob("*.mcap")), capsys)
    t = got["template"]
    assert t.runs.metadata == "breve_run" and t.runs.variant_key == "variant" and t.runs.seed_key == "seed"
    text = out.read_text()
    assert "regime_keys: []            # candidates (values seen): targeting (on, off)" in text
    assert "{topic: /breve/com, field: p_c" in text  # a fixed array of numbers: a vector signal (and its norm)
    assert len(t.metrics) >= 9 and t.figures
    assert all(r["status"] == "ok" for r in got["runs"])


def test_the_pickplace_logs_standard_ros2_messages(pickplace_logs: Path, tmp_path: Path, capsys) -> None:
    out, got = _init_and_run(tmp_path, sorted(pickplace_logs.glob("*.mcap")), capsys)
    text = out.read_text()
    assert "field: position, names: name, select: panda_joint1, unit: rad}" in text  # by name, in rad
    assert "field: pose.position, unit: m}" in text  # geometry_msgs positions in m
    assert "place: {signal: task_phase_data, equals: place}" in text
    assert "shelf (near, far)" in text or "shelf (far, near)" in text
    assert got["raw"]["experiment"] == "pickplace"  # the metadata's campaign, not the folder "logs"


@pytest.mark.skipif(not BAGS, reason="shared rosbag2 test data not found")
@pytest.mark.parametrize("bag", [b for b in BAGS if b.name not in UNDECODABLE], ids=lambda b: b.name)
def test_every_rosbag2_bag(bag: Path, tmp_path: Path, capsys) -> None:
    out, got = _init_and_run(tmp_path, [bag], capsys)
    assert "metadata:" not in got["raw"]["runs"]  # its record 'rosbag2' names no variant: the file name does
    assert not any("no metadata record" in r for run in got["runs"] for r in run["reasons"])


@pytest.mark.skipif(not BAGS, reason="shared rosbag2 test data not found")
def test_a_bag_where_nothing_decodes_is_one_clear_error(tmp_path: Path, capsys) -> None:
    (bag,) = [b for b in BAGS if b.name in UNDECODABLE]
    assert cli_main(["init", str(bag), "--out", str(tmp_path / "s.yaml")]) == EXIT_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wrong_format" in err[0] and str(bag) in err[0]
    assert not (tmp_path / "s.yaml").exists()
    with pytest.raises(StarterError):
        starter_text([bag])


# --- the clock, time fields, joints, orientations, phases ---------------------------------

def test_the_clock_is_a_steady_topic_not_a_burst_or_a_single_message(tmp_path: Path, capsys) -> None:
    """/parameter_events: 7 messages in 7 ms ("909 Hz"); 40 one-message topics before it; the
    1,500-message 50 Hz stream is the clock (before: the burst, a check-in of 7 ms)."""
    t0 = 1_700_000_000_000_000_000
    topics = {f"/config/c{i}": [(t0 + i, {"v": float(i)})] for i in range(40)}
    topics["/parameter_events"] = [(t0 + k * 1_000_000, {"n": k}) for k in range(7)]
    topics["/arm/load"] = [(t0 + k * 20_000_000, {"load": float(np.sin(k / 50))}) for k in range(1500)]
    p = _json_log(tmp_path / "run.mcap", topics)
    out, got = _init_and_run(tmp_path, [p], capsys)
    assert got["raw"]["alignment"]["clock"] == "/arm/load"
    assert got["template"].metrics  # the stream's field is a metric
    assert all(s["topic"] == "/arm/load" for s in _active(got["raw"]).values())


def test_time_fields_are_never_metrics(tmp_path: Path, capsys) -> None:
    """Telemetry with an epoch `timestamp`, a protobuf-style Timestamp {seconds, nanos}, an
    elapsed time `t_rel` advancing 1 s per s and a `sample_time` in epoch ns: none is a metric
    (before: `..._timestamp_p99 = 1.752e+09` first, and the norm of seconds and nanos)."""
    t0 = 1_752_000_000_000_000_000
    msgs = []
    for k in range(400):
        t = t0 + k * 100_000_000
        msgs.append((t, {"timestamp": t / 1e9 - 0.3, "stamp": {"seconds": t // 10**9, "nanos": t % 10**9},
                         "t_rel": k * 0.1, "sample_time": t - 5, "value": float(np.cos(k / 30)), "pressure": 1.0 + k % 7}))
    p = _json_log(tmp_path / "telemetry.mcap", {"/plant/telemetry": msgs})
    out, got = _init_and_run(tmp_path, [p], capsys)
    fields = {s["field"] for s in _active(got["raw"]).values()}
    assert fields == {"value", "pressure"}
    text = out.read_text()
    assert "time-like, not measurements: timestamp, t_rel, sample_time" in text and "stamped: stamp" in text


def test_joint_states_by_name_whether_or_not_the_names_change(tmp_path: Path, capsys) -> None:
    """A JointState whose names never change (the usual case) is read by name too, with each
    signal's values equal to the joint's own (the order in the message shuffled)."""
    joints = ["shoulder", "elbow", "wrist"]
    rng = np.random.default_rng(3)
    msgs, truth = [], {j: [] for j in joints}
    for k in range(300):
        order = list(rng.permutation(joints)) if k > 150 else joints
        q = {j: float(np.sin(k / 20 + i)) for i, j in enumerate(joints)}
        for j in joints:
            truth[j].append(q[j])
        msgs.append(("/joint_states", k * 10_000_000, {"header": {"stamp": stamp(k * 10_000_000), "frame_id": ""},
                                                        "name": order, "position": [q[j] for j in order],
                                                        "velocity": [], "effort": []}))
    p = write_log(tmp_path / "arm.mcap", {"/joint_states": "sensor_msgs/msg/JointState"}, msgs)
    out, got = _init_and_run(tmp_path, [p], capsys)
    active = _active(got["raw"])
    assert {s["select"] for s in active.values()} == set(joints)
    assert all(s["names"] == "name" and s["field"] == "position" and s["unit"] == "rad" for s in active.values())
    metrics = {r["metric"]: r["value"] for r in json.loads((tmp_path / "c" / "metrics.json").read_text())["records"]}
    for name, s in active.items():
        assert metrics[f"{name}_max"] == pytest.approx(max(truth[s["select"]]))


def test_an_orientation_is_an_angle_not_a_norm(tmp_path: Path, capsys) -> None:
    msgs = []
    for k in range(200):
        yaw = k * 0.01
        msgs.append(("/pose", k * 20_000_000, {"header": {"stamp": stamp(k * 20_000_000), "frame_id": "map"},
                                               "pose": {"position": {"x": 0.01 * k, "y": 0.0, "z": 0.0},
                                                        "orientation": {"x": 0.0, "y": 0.0, "z": np.sin(yaw / 2),
                                                                        "w": np.cos(yaw / 2)}}}))
    p = write_log(tmp_path / "pose.mcap", {"/pose": "geometry_msgs/msg/PoseStamped"}, msgs)
    out, got = _init_and_run(tmp_path, [p], capsys)
    sig = got["raw"]["signals"]
    assert sig["pose_pose_orientation_angle"] == {"angle_from_first": "pose_pose_orientation"}
    assert "pose_pose_orientation_norm" not in sig
    metrics = {r["metric"]: r["value"] for r in json.loads((tmp_path / "c" / "metrics.json").read_text())["records"]}
    assert metrics["pose_pose_orientation_angle_max"] == pytest.approx(1.99, abs=1e-9)  # yaw 0 -> 1.99 rad


def test_text_is_a_phase_only_with_few_values_that_persist(tmp_path: Path, capsys) -> None:
    """A task phase (3 values, each held for seconds) is the window; a log line alternating two
    values every message, and a constant text (BatteryState.location), are not."""
    phases = ["approach"] * 100 + ["grasp"] * 100 + ["place"] * 100
    topics = {
        "/task/phase": [(k * 10_000_000, {"phase": p}) for k, p in enumerate(phases)],
        "/log": [(k * 10_000_000 + 1, {"line": "tick" if k % 2 else "tock"}) for k in range(300)],
        "/battery": [(k * 10_000_000 + 2, {"voltage": 24.0 - k * 0.001, "location": "slot 1"}) for k in range(300)],
    }
    p = _json_log(tmp_path / "task.mcap", topics)
    out, got = _init_and_run(tmp_path, [p], capsys)
    windows = got["raw"]["windows"]
    assert set(windows) == {"whole", "approach"} and windows["approach"] == {"signal": "task_phase_phase", "equals": "approach"}
    assert "log_line" not in got["raw"]["signals"] and "battery_location" not in got["raw"]["signals"]


def test_every_signal_is_aligned_by_the_one_rule_and_the_starter_writes_only_what_it_lacks(tmp_path: Path,
                                                                                          capsys) -> None:
    """The starter asks the check-in's alignment rule (analysis.checkin.alignment.alignment_rule)
    and writes no tolerance: each sampled signal gets 5 typical periods of its own topic
    (computed here from the log times with numpy), the one-message topic is a constant (a value
    from the clock's first sample on), and ``hold: true`` only on what the rule would sample but
    is a state: an int64 mode (JSON integers) and a topic logged twice. (Before: a copy of the
    rule wrote long explicit tolerances for both, which made the one-message topic a sampled
    signal with no value before its message, and one tolerance in ``alignment`` for every other
    signal, the clock's.)"""
    topics = {
        "/fast": [(k * 2_000_000, {"a": float(np.sin(k / 9))}) for k in range(2000)],
        "/slow": [(k * 250_000_000, {"b": float(k)}) for k in range(16)],
        "/mode": [(k * 100_000_000, {"mode": k // 10 % 3}) for k in range(40)],
        "/calibration": [(5, {"gain": 2.5})],
        "/limits": [(1_000_000_000, {"max_v": 1.5}), (2_000_000_000, {"max_v": 1.25})],
    }
    p = _json_log(tmp_path / "rates.mcap", topics)
    out, got = _init_and_run(tmp_path, [p], capsys)
    text = out.read_text()
    every = _every_signal(text)  # the commented candidates too
    assert set(every) == {"fast_a", "slow_b", "mode_mode", "calibration_gain", "limits_max_v"}
    assert "tolerance_s" not in got["raw"]["alignment"]
    assert not any(key in s for s in every.values() for key in ("tolerance_s", "align")), every
    assert {n for n, s in every.items() if s.get("hold")} == {"mode_mode", "limits_max_v"}

    raw = dict(got["raw"], signals=every)  # every candidate enabled, as a user would
    template = load_template(_written(tmp_path / "all.yaml", raw))
    log = open_log(p, cache_dir=False)
    sig = evaluate_signals(template, log.arrays, source=str(p), read=log.read)
    for name in ("fast_a", "slow_b"):
        period = float(np.median(np.diff(log.log_times(every[name]["topic"]))))
        assert sig.rules[name].kind == "sampled" and sig.rules[name].tolerance_ns == pytest.approx(5 * period), name
    assert sig.rules["mode_mode"].kind == "state" and sig.rules["limits_max_v"].kind == "state"
    assert sig.rules["calibration_gain"].kind == "constant"
    assert sig.n_unaligned["calibration_gain"] == 0 and np.all(sig.values["calibration_gain"] == 2.5)
    first = np.searchsorted(sig.t_ns, 1_000_000_000)  # a held state has no value before its first message
    assert np.isnan(sig.values["limits_max_v"][:first]).all() and np.isfinite(sig.values["limits_max_v"][first:]).all()


def _written(path: Path, raw: dict) -> Path:
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


# --- runs, the experiment, logs that say little ---------------------------------------------

def test_the_experiment_is_never_named_logs_and_variants_come_from_file_names(tmp_path: Path, capsys) -> None:
    project = tmp_path / "arm_tuning"
    day = project / "logs" / "2026-12-16"
    day.mkdir(parents=True)
    for variant in ("incumbent", "stiff"):
        _json_log(day / f"{variant}.mcap", {"/effort": [(k * 10_000_000, {"e": float(k % 17)}) for k in range(100)]})
    out = project / "checkin.yaml"
    assert cli_main(["init", str(day), "--out", str(out)]) == EXIT_OK
    raw = yaml.safe_load(out.read_text())
    assert raw["experiment"] == "arm_tuning" and raw["runs"]["path"] == "logs/2026-12-16"
    assert raw["runs"]["incumbent"] == "incumbent" and "metadata" not in raw["runs"]
    assert "each run's variant is its file name" in out.read_text()
    capsys.readouterr()


def test_runs_path_resolves_to_the_same_folder_from_anywhere_in_the_project(tmp_path: Path, monkeypatch, capsys) -> None:
    """init from a subfolder writes runs.path relative to the project root, where `run` resolves
    it (before: relative to the current folder: the starter failed at once)."""
    root = tmp_path / "proj"
    (root / ".checkin").mkdir(parents=True)
    day = root / "data" / "night1"
    day.mkdir(parents=True)
    _json_log(day / "a.mcap", {"/x": [(k * 10_000_000, {"v": float(k)}) for k in range(50)]})
    deep = root / "analysis" / "deeper"
    deep.mkdir(parents=True)
    monkeypatch.chdir(root / "analysis")
    assert cli_main(["init", "../data/night1", "--out", "checkin.yaml"]) == EXIT_OK
    assert yaml.safe_load((root / "analysis" / "checkin.yaml").read_text())["runs"]["path"] == "data/night1"
    for where in (root, deep, root / "data"):
        monkeypatch.chdir(where)
        template = os.path.relpath(root / "analysis" / "checkin.yaml", where)
        assert cli_main(["run", template, "--no-cache", "--jobs", "1", "--out", str(tmp_path / f"c_{where.name}")]) \
            == EXIT_OK, capsys.readouterr().err
    # no marker yet: the template's folder becomes the project (init marks it)
    fresh = tmp_path / "fresh"
    (fresh / "sub").mkdir(parents=True)
    monkeypatch.chdir(fresh)
    assert cli_main(["init", str(day), "--out", "checkin.yaml"]) == EXIT_OK
    assert (fresh / ".checkin").is_dir()
    monkeypatch.chdir(fresh / "sub")
    assert cli_main(["run", "../checkin.yaml", "--no-cache", "--jobs", "1", "--out", str(tmp_path / "c_fresh")]) == EXIT_OK


def test_a_recording_of_text_only_says_so_and_runs(tmp_path: Path, capsys) -> None:
    p = write_log(tmp_path / "chatter.mcap", {"/chatter": "std_msgs/msg/String"},
                  [("/chatter", k * 100_000_000, {"data": f"hello {k}"}) for k in range(30)])
    out, got = _init_and_run(tmp_path, [p], capsys)
    assert "no number a metric can reduce" in out.read_text()
    assert got["raw"]["metrics"] == {"chatter_data_count": {"reducer": "count", "signal": "chatter_data"}}


def test_a_folder_of_files_that_are_not_mcap_is_one_line(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    for name in ("a.mcap", "b.mcap"):
        (folder / name).write_text("not an mcap file")
    assert cli_main(["init", str(folder), "--out", str(tmp_path / "s.yaml")]) == EXIT_ERROR
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not an MCAP file" in err and not (tmp_path / "s.yaml").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli_main(["init", str(empty), "--out", str(tmp_path / "s.yaml")]) == EXIT_ERROR
    assert "no MCAP file" in capsys.readouterr().err


# --- issue 25: the starter's own output --------------------------------------------------------

def test_names_with_newlines_quotes_and_yaml_words_do_not_break_the_yaml(tmp_path: Path, capsys) -> None:
    """A topic and a JSON field holding a newline (no template can name them: left out, the topic
    escaped in its comment), phase values holding a newline, quotes, '#' and YAML words, a field
    named like a YAML word: the starter loads and the phase window's value reads back exactly."""
    odd = 'grasp "now"\n# not a comment: yes'
    topics = {
        "/bad\ntopic": [(k * 10_000_000, {"v": float(k)}) for k in range(100)],
        "/task": [(k * 10_000_000 + 1, {"phase": odd if k >= 50 else "on", "y": float(k % 9), "bad\nfield": 1.0 * k})
                  for k in range(100)],
    }
    p = _json_log(tmp_path / "odd.mcap", topics)
    out, got = _init_and_run(tmp_path, [p], capsys)
    text = out.read_text()
    assert "/bad\\ntopic" in text and "a template cannot name it" in text
    windows = got["template"].windows
    phase = next(w for n, w in windows.items() if n != "whole")
    assert phase.equals in (odd, "on")
    assert {s.field for s in got["template"].signals.values() if s.kind == "topic"} == {"phase", "y"}


def test_an_invalid_starter_never_replaces_a_template(demo_logs: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    """Built, checked as a template, then renamed in: with --force or without, a starter that
    does not load leaves the user's file as it was and no temp file behind."""
    import analysis.checkin.starter as starter

    out = tmp_path / "mine.yaml"
    out.write_text("my own template\n")
    assert cli_main(["init", str(demo_logs / "incumbent.mcap"), "--out", str(out)]) == EXIT_ERROR
    assert out.read_text() == "my own template\n" and "--force" in capsys.readouterr().err
    real = starter.render
    monkeypatch.setattr(starter, "render", lambda *a: real(*a).replace("version: 1", "version: 1\nbogus_key: 1"))
    assert cli_main(["init", str(demo_logs / "incumbent.mcap"), "--out", str(out), "--force"]) == EXIT_ERROR
    err = capsys.readouterr().err
    assert "does not load" in err and "bogus_key" in err and err.strip().count("\n") == 0
    assert out.read_text() == "my own template\n" and sorted(p.name for p in tmp_path.iterdir()) == ["mine.yaml"]
    monkeypatch.setattr(starter, "render", real)
    assert cli_main(["init", str(demo_logs / "incumbent.mcap"), "--out", str(out), "--force"]) == EXIT_OK
    assert load_template(out).experiment


def test_a_starter_of_12000_channels_is_bounded_and_loads(tmp_path: Path, capsys) -> None:
    """12,000 one-message channels (before: a starter over the 1 MiB template bound that no
    command reads): the most relevant are read, the rest counted, the file far under the bound."""
    from tests.ingest.conftest import write_many_channels

    p = write_many_channels(tmp_path / "many.mcap", 12_000)
    out = tmp_path / "s.yaml"
    assert cli_main(["init", str(p), "--out", str(out)]) == EXIT_OK
    size = out.stat().st_size
    assert size < MAX_BYTES / 4, size
    text = out.read_text()
    assert "Not in this starter: 11952 topic(s)" in text and "... and 11752 more" in text
    load_template(out)
    capsys.readouterr()
