"""``checkin info``: text and JSON, through the CLI entry point."""
from __future__ import annotations

import json
from pathlib import Path

from analysis.cli import main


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
    assert rc == 2
    assert "missing.mcap" in cap.err and "no such file" in cap.err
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
