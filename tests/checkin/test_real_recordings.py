"""`checkin info`, `checkin init` and `checkin run` on 14 recordings made by 5 other projects
(evo, PlotJuggler, robot_localization, InOrbit's samples, Foxglove's tutorials; ROS 2 CDR from
rosbag2 and from ROS 1 / SQLite bags converted with rosbags, and JSON), kept in the shared test
data (``real-recordings/``, its README names each file's source, commit and licence), as a new
user would bring them. ``python scripts/real_recordings.py place --mirror DIR`` rebuilds that
folder from tests/data/real_recordings.toml (repository, commit, path, conversion, sha256).

For each: ``info`` exits 0 with no damage and exactly the gaps reviewed by eye (README); every
decoded value equals the reference decoders' (mcap-ros2-support, json); ``init`` writes the
starter committed under tests/data/real_starters/ (reviewed by eye; ``BREVE_UPDATE_STARTERS=1``
rewrites them), which loads and runs with exit 0, every run ``ok`` with no damage; no metric
reduces a time field; no signal writes a tolerance and the run aligns each by the one rule (a
sampled one within 5 typical periods of its own topic, recomputed here); every metric's coverage
equals numpy's count on the log times, and the low ones are those reviewed; joints are by name;
metrics of the clock topic's signals equal numpy on the reference decode.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from analysis.cli import EXIT_OK
from analysis.cli import main as cli_main
from analysis.schema.template import load_template
from tests.conftest import REAL_RECORDINGS, REAL_RECORDINGS_MISSING, REPO

EXPECTED_STARTERS = REPO / "tests" / "data" / "real_starters"
#: file -> {topic: gaps} as reviewed (README.md beside the recordings says what each gap is)
GAPS: dict[str, dict[str, int]] = {
    "evo/ROS_example.mcap": {"groundtruth": 85},
    "evo/nav2_turtlebot.mcap": {"/odom": 3, "/tf": 3, "/amcl_pose": 1},
    "evo/tf_example_bag.mcap": {},
    "evo/tf_example_db3.mcap": {},
    "foxglove-tutorials/foxglove_eip_bridge_2025-07-04_17-53-27.mcap": {},
    "foxglove-tutorials/tutorial.mcap": {},
    "inorbit/fake_sensors_sample.mcap": {},
    "plotjuggler/example.mcap": {"/turtle1/cmd_vel": 12},  # (before: /tf, two broadcasters, 1,343 "gaps")
    "plotjuggler/fake_joint_state.mcap": {},
    "plotjuggler/out.mcap": {},
    "plotjuggler/rosbag2_test.mcap": {},
    "plotjuggler/tilt_laser.mcap": {t: 2 for t in ("/gravity_vector", "/magnetic_vector", "/imu_data", "/info_gps",
                                                   "/position_gps", "/temperature", "/velocity", "/tf", "/scan")},
    "robot_localization/test1.mcap": {},
    "robot_localization/test2.mcap": {},
}
#: file -> the signals whose metrics are low-coverage (below 0.95 of the clock samples), as reviewed:
#: evo's ROS_example logs the two SLAM estimates from 13 % into the ground truth's clock. Every
#: other recording's pauses (nav2_turtlebot's /odom and /amcl_pose, tilt_laser's 2 gaps of every
#: topic, test2's repeated log times) cost a metric at most 1 % of its clock samples
#: (``_coverage_is_the_topics_own`` recomputes each with numpy), so no run is ever damaged for them.
LOW_COVERAGE: dict[str, set[str]] = {
    "evo/ROS_example.mcap": {"ORB_SLAM_pose_position_norm", "S_PTAM_pose_position_norm",
                             "ORB_SLAM_pose_orientation_angle", "S_PTAM_pose_orientation_angle"},
}
TIME_LEAVES = {"stamp", "timestamp", "time", "sec", "nanosec", "secs", "nsecs", "seconds", "nanos"}
#: messages per channel compared with the reference decoders
COMPARED = 300

needs_data = pytest.mark.skipif(not REAL_RECORDINGS.is_dir(), reason=REAL_RECORDINGS_MISSING)


def _flat(value: Any, prefix: str, out: dict[str, Any]) -> None:
    """A decoded message (mcap-ros2 object or JSON) as our column keys: nested names joined by
    '.', a sequence of structs as one list per leaf."""
    slots = getattr(value, "__slots__", None)
    if slots is None and dataclasses.is_dataclass(value):
        slots = [f.name for f in dataclasses.fields(value) if not f.name.startswith("__")]
    if isinstance(value, dict) or slots is not None:
        items = value.items() if isinstance(value, dict) else ((k, getattr(value, k)) for k in slots)
        for k, v in items:
            _flat(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(value, (list, tuple)) and value and (isinstance(value[0], dict) or hasattr(value[0], "__slots__")
                                                           or dataclasses.is_dataclass(value[0])):
        rows = []
        for v in value:
            row: dict[str, Any] = {}
            _flat(v, prefix, row)
            rows.append(row)
        for k in rows[0]:
            out[k] = [r[k] for r in rows]
    else:
        seq = isinstance(value, (list, tuple, bytes, np.ndarray))
        out[prefix] = (value.tolist() if isinstance(value, np.ndarray) else list(value)) if seq else value


def _reference(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Every message of every channel in log-time order, decoded by mcap-ros2-support (CDR) or
    json, flattened."""
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    out: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    with open(path, "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(log_time_order=True):
            if channel.message_encoding == "json":
                decoded: Any = json.loads(message.data)
            else:
                if channel.id not in decoders:
                    try:
                        decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                    except NameError:  # a field name ROS 2 forbids (camelCase, ROS 1 types): the second library
                        decoders[channel.id] = _rosbags_decoder(schema.name, schema.data.decode())
                decoded = decoders[channel.id](message.data)
            row: dict[str, Any] = {}
            _flat(decoded, "", row)
            out.setdefault(channel.topic, []).append((message.log_time, row))
    return out


def _rosbags_decoder(name: str, text: str) -> Any:
    """rosbags' CDR deserializer for a concatenated ros2msg schema (``MSG:`` sections)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    def full(n: str) -> str:
        return n if "/msg/" in n else n.replace("/", "/msg/", 1)

    store = get_typestore(Stores.EMPTY)
    parts = re.split(r"^=+\s*$", text, flags=re.M)
    types = dict(get_types_from_msg(parts[0], full(name)))
    for part in parts[1:]:
        head, _, body = part.strip().partition("\n")
        types.update(get_types_from_msg(body, full(head.removeprefix("MSG:").strip())))
    store.register(types)
    return lambda data: store.deserialize_cdr(data, full(name))


def _same(ours: Any, ref: Any) -> bool:
    if isinstance(ref, list):
        a = np.asarray(ours).tolist() if not isinstance(ours, list) else ours
        return len(a) == len(ref) and all(_same(x, y) for x, y in zip(a, ref, strict=True))
    if isinstance(ref, float) or isinstance(ours, float):
        return bool(np.float64(ours) == np.float64(ref) or (np.isnan(np.float64(ours)) and np.isnan(np.float64(ref))))
    return bool(ours == ref)


@needs_data
@pytest.mark.parametrize("name", sorted(GAPS))
def test_info_is_exact_with_no_damage_and_only_the_real_gaps(name: str, capsys) -> None:
    from analysis.ingest import open_log

    path = REAL_RECORDINGS / name
    assert cli_main(["info", "--json", "--no-cache", str(path)]) == EXIT_OK
    d = json.loads(capsys.readouterr().out)
    assert d["damage"] == [] and all(c["decoded"] for c in d["channels"])
    assert {c["topic"]: c["gaps"]["count"] for c in d["channels"] if c["gaps"]["count"]} == GAPS[name]
    log = open_log(path, cache_dir=False)
    for topic, msgs in _reference(path).items():
        cols = log.arrays(topic)
        np.testing.assert_array_equal(cols["log_time_ns"], [t for t, _ in msgs])
        for i, (_, row) in enumerate(msgs[:COMPARED]):
            for key, ref in row.items():
                if key not in cols:
                    assert ref in ([], None), (topic, key)  # schemaless JSON: a key no message fills
                    continue
                assert _same(cols[key][i], ref), (topic, key, i, cols[key][i], ref)


def _starter_name(name: str) -> str:
    return name.replace("/", "__").removesuffix(".mcap") + ".yaml"


def _normalized(text: str, project: Path) -> str:
    return text.replace(str(REAL_RECORDINGS), "<real-recordings>").replace(str(project), "<project>")


@needs_data
@pytest.mark.parametrize("name", sorted(GAPS))
def test_init_writes_the_reviewed_starter_which_runs(name: str, tmp_path: Path, capsys) -> None:
    path = REAL_RECORDINGS / name
    project = tmp_path / "project"
    project.mkdir()
    out = project / "checkin.yaml"
    assert cli_main(["init", str(path), "--out", str(out)]) == EXIT_OK
    text = out.read_text()
    expected = EXPECTED_STARTERS / _starter_name(name)
    if os.environ.get("BREVE_UPDATE_STARTERS"):
        expected.parent.mkdir(parents=True, exist_ok=True)
        expected.write_text(_normalized(text, project))
    assert _normalized(text, project) == expected.read_text()
    template = load_template(out)
    code = cli_main(["run", str(out), "--out", str(tmp_path / "c"), "--no-cache", "--jobs", "1"])
    assert code == EXIT_OK, capsys.readouterr().err[-2000:]
    runs = json.loads((tmp_path / "c" / "runs.json").read_text())["runs"]
    for run in runs:  # intact bytes: never damaged (a topic's pause is its metrics' coverage)
        assert run["status"] == "ok" and not run["damage"], (run["status"], run["reasons"])
    records = json.loads((tmp_path / "c" / "metrics.json").read_text())["records"]
    assert records and all(r["value"] is not None for r in records)
    topic_signals = {n: s for n, s in template.signals.items() if s.kind == "topic"}
    for s in topic_signals.values():
        assert s.field is not None and not TIME_LEAVES & set(s.field.split(".")), s
    for r in records:  # no time field reduced: no value of an epoch's magnitude
        assert r["value"] is None or abs(r["value"]) < 1e8, r
    rules = _aligned_by_the_rule(path, template, topic_signals)
    _coverage_is_the_topics_own(path, template, records, rules, LOW_COVERAGE.get(name, set()))
    _clock_metrics_equal_numpy(path, template, records)


def _aligned_by_the_rule(path: Path, template, signals: dict) -> dict:
    """The starter writes no tolerance (nor ``align``): the run aligns each signal by the one
    rule, which gives a sampled signal 5 typical periods of its own topic (the time-weighted
    median interval, computed here with numpy) and a state or a one-shot topic no bound."""
    from analysis.checkin.alignment import is_latched
    from analysis.checkin.signals import evaluate_signals
    from analysis.ingest import open_log

    log = open_log(path, cache_dir=False)
    latched = {c.topic for c in log.channels if is_latched(c.metadata)}
    sig = evaluate_signals(template, log.arrays, source=str(path), read=log.read, latched=latched)
    for name, s in signals.items():
        assert s.tolerance_s is None and s.align is None, name
        rule = sig.rules[name]
        t = np.sort(log.log_times(s.topic))
        if rule.kind != "sampled":
            logged = log.arrays(s.topic).get(s.field)  # text, a flag, an 8- or 16-bit integer: a state
            state = logged is not None and (logged.dtype.kind in "bO" or (logged.dtype.kind in "iu"
                                                                          and logged.dtype.itemsize <= 2))
            assert rule.tolerance_ns is None and (s.hold or s.topic in latched or len(np.unique(t)) == 1 or state), name
            continue
        d = np.sort(np.diff(t).astype(np.float64))
        period = d[np.searchsorted(np.cumsum(d), d.sum() / 2)]
        assert rule.tolerance_ns == pytest.approx(5 * period, rel=1e-9, abs=1), (name, rule, period)
    return sig.rules


def _coverage_is_the_topics_own(path: Path, template, records: list[dict], rules: dict, low: set[str]) -> None:
    """Each record's coverage is the fraction of the clock's log times at which every topic
    signal under its signal has a sample by the rule: a previous one within the tolerance
    (sampled), any previous one (a state), always (a constant); computed here with numpy on the
    log times. The low-coverage ones are exactly ``low``."""
    from analysis.ingest import open_log

    log = open_log(path, cache_dir=False)
    tc = np.unique(log.log_times(template.alignment.clock))

    def has(name: str) -> np.ndarray:
        spec = template.signals[name]
        if spec.kind != "topic":
            return np.logical_and.reduce([has(i) for i in spec.inputs])
        rule, t = rules[name], np.unique(log.log_times(spec.topic))
        if rule.kind == "constant":
            return np.ones(tc.size, bool)
        assert rule.method == "previous", (name, rule)
        idx = np.searchsorted(t, tc, side="right") - 1
        got = idx >= 0
        if rule.kind == "sampled":
            got &= tc - t[np.clip(idx, 0, None)] <= rule.tolerance_ns
        return got

    for r in records:
        assert r["window"] == "whole", r
        assert r["coverage"] == pytest.approx(float(np.mean(has(r["signal"]))), abs=1e-12), r
        assert (r["coverage"] < r["min_coverage"]) == (r["signal"] in low), r
    assert low <= {r["signal"] for r in records}


def _clock_metrics_equal_numpy(path: Path, template, records: list[dict]) -> None:
    """Metrics of signals read from the clock topic itself (one sample per clock tick): numpy's
    percentile / median / max of the reference decoder's values."""
    ref = _reference(path)
    clock = template.alignment.clock
    msgs = ref[clock]
    last: dict[int, dict[str, Any]] = {}
    for t, row in msgs:
        last[t] = row  # several at one log time: the last written
    rows = [last[t] for t in sorted(last)]
    fns = {"p99": lambda v: np.percentile(v, 99), "median": np.median, "max": np.max}
    checked = 0
    for r in records:
        spec = template.metrics[r["metric"]]
        sig = template.signals[spec.signal]
        src = template.signals[sig.inputs[0]] if sig.kind == "norm" else sig
        if src.kind != "topic" or src.topic != clock or spec.reducer not in fns:
            continue
        if src.names:
            values = [row[src.field][list(row[src.names]).index(src.select[0])] for row in rows]
        elif sig.kind == "norm":
            leaves = [k for k in rows[0] if k.startswith(src.field + ".")] or [src.field]
            values = [float(np.linalg.norm(np.concatenate([np.ravel(row[k]) for k in leaves]).astype(np.float64)))
                      for row in rows]
        else:
            values = [row[src.field] for row in rows]
        assert r["value"] == pytest.approx(float(fns[spec.reducer](np.asarray(values, dtype=np.float64))), rel=1e-9), r
        checked += 1
    on_clock = [m for m in template.metrics.values() if m.reducer in fns and template.signals[m.signal].kind == "topic"
                and template.signals[m.signal].topic == clock]
    assert checked >= len(on_clock)


def test_the_manifest_names_every_recording_reviewed() -> None:
    """tests/data/real_recordings.toml (which scripts/real_recordings.py places) lists exactly
    the recordings reviewed here, each with a source commit, licence and sha256."""
    data = tomllib.loads((REPO / "tests" / "data" / "real_recordings.toml").read_text())
    assert sorted(data["files"]) == sorted(GAPS)
    for f in data["files"].values():
        assert re.fullmatch(r"[0-9a-f]{64}", f["sha256"]) and f.get("convert") in (None, "rosbags"), f
        assert re.fullmatch(r"[0-9a-f]{40}", data["repos"][f["repo"]]["commit"]) and data["repos"][f["repo"]]["licence"]


@needs_data
def test_every_recording_is_listed_with_its_source() -> None:
    readme = (REAL_RECORDINGS / "README.md").read_text()
    files = sorted(str(p.relative_to(REAL_RECORDINGS)) for p in REAL_RECORDINGS.glob("*/*.mcap"))
    assert files == sorted(GAPS) and len(files) >= 8 and len({f.split("/")[0] for f in files}) >= 4
    manifest = tomllib.loads((REPO / "tests" / "data" / "real_recordings.toml").read_text())["files"]
    for f in files:
        assert f"`{f}`" in readme
        digest = hashlib.sha256((REAL_RECORDINGS / f).read_bytes()).hexdigest()
        assert digest == manifest[f]["sha256"], f"{f} is not the manifest's: python scripts/real_recordings.py check"
    assert sorted(p.name for p in EXPECTED_STARTERS.glob("*.yaml")) == sorted(_starter_name(f) for f in files)
