"""``checkin info``: text and JSON, through the CLI entry point."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import main
from analysis.ingest import open_log
from analysis.ingest.info import TEXT_VALUES, describe


def test_info_text(counter_log: Path, capsys, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["info", "--no-cache", str(counter_log)]) == 0
    out = capsys.readouterr().out
    assert "/counter" in out and "2000" in out and "1000.0" in out  # count and Hz
    assert "breve_run" in out and "targeting: on" in out and "config.yaml" in out
    assert "damage: none" in out


def test_info_json_several_and_missing(counter_log: Path, rosbag2_dir: Path, capsys, tmp_path: Path) -> None:
    bad = rosbag2_dir / "rosbag2_tests/resources/mcap/wrong_rmw_test/wrong_rmw_test_0.mcap"
    rc = main(["info", "--json", "--cache", str(tmp_path / "cache"), str(counter_log), str(bad), str(tmp_path / "missing.mcap")])
    cap = capsys.readouterr()
    assert rc == 1  # done, but incomplete: two logs described, one refused (never "nothing done")
    assert cap.err.count("\n") == 1 and "missing.mcap" in cap.err and "no such file" in cap.err
    data = json.loads(cap.out)
    assert [d["path"] for d in data] == [str(counter_log), str(bad)]
    ch = {c["topic"]: c for c in data[0]["channels"]}
    assert ch["/counter"]["count"] == 2000 and ch["/counter"]["decoded"] is True and ch["/counter"]["error"] is None
    assert abs(ch["/slow"]["rate_hz"] - 100.0) < 1e-6
    assert data[0]["metadata"] == {"breve_run": {"run_id": "r1", "targeting": "on"}}
    wrong = data[1]["channels"][0]
    assert wrong["decoded"] is False and "wrong_format" in wrong["error"] and "/test_topic" in wrong["error"]


def test_info_reports_damage_and_gaps(counter_log: Path, capsys, tmp_path: Path) -> None:
    data = bytearray(counter_log.read_bytes())
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bytes(data[: len(data) // 2]))
    assert main(["info", "--json", "--no-cache", str(cut)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert any(x["kind"] == "truncated" for x in d["damage"])
    assert main(["info", "--no-cache", str(cut)]) == 0
    assert "truncated at byte" in capsys.readouterr().out


def test_info_not_mcap_one_line(tmp_path: Path, capsys) -> None:
    p = tmp_path / "x.mcap"
    p.write_text("nope")
    assert main(["info", "--no-cache", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(p) in err and "not an MCAP file" in err


def test_info_gaps_and_no_decode(tmp_path: Path, capsys, helpers) -> None:
    from mcap.writer import Writer

    p = tmp_path / "gap.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", helpers.COUNTER_DEF.encode())
        ch = w.register_channel("/counter", "cdr", sid)
        for i in [*range(0, 500), *range(600, 1000)]:  # 100 ms hole in a 1 kHz stream
            w.add_message(ch, log_time=i * 1_000_000, data=helpers.counter_payload(i), publish_time=0)
        w.finish()
    assert main(["info", "--json", "--no-decode", "--no-cache", str(p)]) == 0
    d = json.loads(capsys.readouterr().out)
    c = d["channels"][0]
    assert c["gaps"]["count"] == 1 and abs(c["gaps"]["longest_s"] - 0.101) < 1e-9
    assert c["gaps"]["at_ns"] == 499 * 1_000_000
    assert c["decoded"] is None and c["count"] == 900
    assert main(["info", "--no-cache", str(p)]) == 0
    assert "1 (max 0.101 s)" in capsys.readouterr().out


# --- issue 23: several publishers, exit codes, one pass; issue 21 item 6: names and text values ---

def _two_broadcaster_tf(path: Path, helpers, cycles: int = 1343, hole_at: int | None = None) -> Path:
    """Two broadcasters 0.4 ms apart every 16 ms on one topic (PlotJuggler's example.bag /tf),
    optionally with one 300 ms hole."""
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", helpers.COUNTER_DEF.encode())
        ch = w.register_channel("/tf", "cdr", sid)
        t = 0
        for i in range(cycles):
            t += 300_000_000 if i == hole_at else 16_000_000
            for k, dt in enumerate((0, 400_000)):
                w.add_message(ch, log_time=t + dt, data=helpers.counter_payload(2 * i + k), publish_time=0)
        w.finish()
    return path


def test_a_topic_of_two_broadcasters_has_no_gap_per_cycle(tmp_path: Path, helpers, capsys) -> None:
    p = _two_broadcaster_tf(tmp_path / "tf.mcap", helpers)
    assert main(["info", "--json", "--no-cache", "--no-decode", str(p)]) == 0
    g = json.loads(capsys.readouterr().out)["channels"][0]["gaps"]
    assert g["count"] == 0 and g["period_s"] == pytest.approx(0.0156)  # (before: 1,342 "gaps")
    p = _two_broadcaster_tf(tmp_path / "tf_hole.mcap", helpers, hole_at=600)
    assert main(["info", "--json", "--no-cache", "--no-decode", str(p)]) == 0
    g = json.loads(capsys.readouterr().out)["channels"][0]["gaps"]
    assert g["count"] == 1 and g["longest_s"] == pytest.approx(0.2996)  # a real hole is still one


def test_gaps_against_an_independent_count() -> None:
    """The rule (intervals > 5 typical periods; the typical period the time-weighted median
    interval), checked against a plain loop on random streams."""
    from analysis.ingest.info import gaps

    rng = np.random.default_rng(7)
    for _ in range(50):
        d = rng.choice([1_000, 9_000, 200_000], size=int(rng.integers(5, 400)), p=[0.45, 0.5, 0.05])
        t = np.concatenate([[0], np.cumsum(d)]).astype(np.int64)
        total, acc, period = d.sum(), 0, None
        for x in sorted(d):
            acc += x
            if acc >= total / 2:
                period = x
                break
        expect = [x for x in d if x > 5 * period]
        got = gaps(rng.permutation(t))
        assert got["count"] == len(expect) and got["period_s"] == pytest.approx(period * 1e-9)
        if expect:
            assert got["longest_s"] == pytest.approx(max(expect) * 1e-9)


def test_some_logs_refused_is_exit_1_none_read_is_one_line_exit_2(counter_log: Path, tmp_path: Path, capsys) -> None:
    bad = [tmp_path / "a.mcap", tmp_path / "b.mcap"]
    for p in bad:
        p.write_text("not mcap")
    assert main(["info", "--no-cache", str(counter_log), str(bad[0])]) == 1
    cap = capsys.readouterr()
    assert "/counter" in cap.out and cap.err.strip().count("\n") == 0 and str(bad[0]) in cap.err
    folder = tmp_path / "only_bad"
    folder.mkdir()
    for p in bad:
        (folder / p.name).write_text("not mcap")
    assert main(["info", "--no-cache", str(folder)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.strip().count("\n") == 0 and "not an MCAP file" in cap.err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["info", str(empty)]) == 2
    assert "no MCAP file" in capsys.readouterr().err


def test_no_decode_compiles_no_decoder(counter_log: Path) -> None:
    log = open_log(counter_log, cache_dir=False)
    d = describe(log, decode=False)
    assert d["channels"][0]["decoded"] is None and "fast_path" not in d["channels"][0]
    assert not log._decoders and not log._by_schema


def test_info_reads_each_chunk_once(counter_log: Path, monkeypatch) -> None:
    import analysis.ingest.log as logmod

    calls: list[int] = []
    real = logmod.ck.read_chunk

    def counting(fh, ref, limits):
        calls.append(ref.offset)
        return real(fh, ref, limits)

    monkeypatch.setattr(logmod.ck, "read_chunk", counting)
    log = open_log(counter_log, cache_dir=False)
    describe(log, decode=True)
    chunks = [r.offset for r in log._scan.chunks]
    assert len(chunks) > 3 and sorted(calls) == sorted(chunks)  # decoded and CRC-checked in one pass


def test_info_shows_joint_names_and_text_values(tmp_path: Path, capsys) -> None:
    """What a template must spell: each name array's names (fixed, and a joint joining later),
    each text field's distinct values with counts, the most frequent first, at most TEXT_VALUES."""
    from tests.ros2_std import stamp, write_log

    joints = ["shoulder", "elbow", "wrist"]
    msgs = []
    for i in range(40):
        names = joints if i < 30 else [*joints, "gripper"]
        msgs.append(("/joint_states", i * 10_000_000, {"header": {"stamp": stamp(i), "frame_id": ""}, "name": names,
                                                        "position": [0.1 * i] * len(names), "velocity": [], "effort": []}))
        msgs.append(("/phase", i * 10_000_000 + 1, {"data": "approach" if i < 10 else "grasp" if i < 35 else "place"}))
        msgs.append(("/log", i * 10_000_000 + 2, {"data": f"line {i % 20}"}))
    p = write_log(tmp_path / "arm.mcap", {"/joint_states": "sensor_msgs/msg/JointState", "/phase": "std_msgs/msg/String",
                                          "/log": "std_msgs/msg/String"}, msgs)
    assert main(["info", "--json", "--no-cache", str(p)]) == 0
    ch = {c["topic"]: c for c in json.loads(capsys.readouterr().out)["channels"]}
    names = ch["/joint_states"]["values"]["name"]
    assert names == {"kind": "names", "distinct": 4, "names": [*joints, "gripper"], "layouts": 2}
    assert ch["/phase"]["values"]["data"] == {"kind": "text", "distinct": 3,
                                              "values": [["grasp", 25], ["approach", 10], ["place", 5]]}
    log_values = ch["/log"]["values"]["data"]
    assert log_values["distinct"] == 20 and len(log_values["values"]) == TEXT_VALUES
    assert all(n == 2 for _, n in log_values["values"])
    assert main(["info", "--no-cache", str(p)]) == 0
    out = capsys.readouterr().out
    assert "/joint_states name: 4 names; 2 different lists: shoulder, elbow, wrist, gripper" in out
    assert '/phase data: text, 3 distinct: "grasp" x25, "approach" x10, "place" x5' in out
    assert "(+8 more distinct)" in out


def test_a_name_with_a_newline_stays_on_one_line(tmp_path: Path, capsys) -> None:
    from tests.ros2_std import write_log

    p = write_log(tmp_path / "nl.mcap", {"/phase": "std_msgs/msg/String"},
                  [("/phase", i, {"data": "two\nlines" if i % 2 else "one"}) for i in range(6)])
    assert main(["info", "--no-cache", str(p)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("  /phase data"))
    assert '"two\\nlines" x3' in line
