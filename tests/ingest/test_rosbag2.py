"""Every real rosbag2 MCAP file opens, lists the summary's counts and decodes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from analysis.ingest import open_log
from analysis.ingest.errors import IngestError


def _summary(path: Path):
    with open(path, "rb") as fh:
        return make_reader(fh).get_summary()


def test_every_file_opens_with_summary_counts_and_decodes(rosbag2_mcaps: list[Path]) -> None:
    assert len(rosbag2_mcaps) >= 20
    for p in rosbag2_mcaps:
        log = open_log(p, cache_dir=False)
        s = _summary(p)
        assert log.damage == [], p
        want = {c.topic: s.statistics.channel_message_counts.get(cid, 0) for cid, c in s.channels.items()}
        assert {c.topic: c.count for c in log.channels} == want, p
        if "wrong_rmw" in p.name:
            continue
        for c in log.channels:
            cols = log.arrays(c.topic)
            assert len(cols["log_time_ns"]) == c.count, (p, c.topic)


def test_values_equal_mcap_ros2_support(rosbag2_dir: Path) -> None:
    from mcap_ros2.decoder import DecoderFactory

    p = rosbag2_dir / "rosbag2_tests/resources/mcap/cdr_test/cdr_test_0.mcap"
    log = open_log(p, cache_dir=False)
    with open(p, "rb") as fh:
        ref = {}
        for _, ch, m, msg in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            ref.setdefault(ch.topic, []).append((m.log_time, msg))
    basic = log.arrays("/test_topic")
    for key in ["bool_value", "float32_value", "int64_value", "uint64_value", "char_value"]:
        np.testing.assert_array_equal(basic[key], [getattr(m, key) for _, m in ref["/test_topic"]], err_msg=key)
    arr = log.arrays("/array_topic")
    np.testing.assert_array_equal(arr["log_time_ns"], [t for t, _ in ref["/array_topic"]])
    for i, (_, m) in enumerate(ref["/array_topic"]):
        assert list(arr["string_values"][i]) == list(m.string_values)
        np.testing.assert_array_equal(arr["float64_values_default"][i], m.float64_values_default)
        np.testing.assert_array_equal(arr["uint64_values_default"][i], m.uint64_values_default)
        np.testing.assert_array_equal(arr["defaults_values.int16_value"][i], [d.int16_value for d in m.defaults_values])
        assert arr["alignment_check"][i] == m.alignment_check


def test_service_events_decode_where_other_readers_fail(rosbag2_dir: Path) -> None:
    """AddTwoInts: every response's sum equals the request's a + b of the same sequence number."""
    p = rosbag2_dir / "rosbag2_cpp/test/rosbag2_cpp/bags/only_services.mcap"
    from mcap_ros2._vendor.rosidl_adapter.parser import InvalidSpecification
    from mcap_ros2.decoder import DecoderFactory

    with open(p, "rb") as fh, pytest.raises(InvalidSpecification):
        for _ in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            pass
    a = open_log(p, cache_dir=False).arrays("/add_two_ints/_service_event")
    req = {int(s): (int(x[0]), int(y[0])) for s, x, y in zip(a["info.sequence_number"], a["request.a"], a["request.b"], strict=True) if len(x)}
    resp = {int(s): int(z[0]) for s, z in zip(a["info.sequence_number"], a["response.sum"], strict=True) if len(z)}
    assert req and resp and set(resp) <= set(req)
    assert all(resp[s] == req[s][0] + req[s][1] for s in resp)
    assert set(a["info.event_type"].tolist()) <= {0, 1, 2, 3}
    b = open_log(rosbag2_dir / "rosbag2_tests/resources/mcap/bag_with_topics_and_service_events/bag_with_topics_and_service_events.mcap",
                 cache_dir=False).arrays("/test_service1/_service_event")
    assert len(b["log_time_ns"]) == 4
    assert all(len(r) + len(s) == 1 for r, s in zip(b["request.string_value"], b["response.string_value"], strict=True))


def test_legacy_schema_name(rosbag2_dir: Path) -> None:
    log = open_log(rosbag2_dir / "rosbag2_transport/test/resources/mcap/test_bag_for_seek/test_bag_for_seek_0.mcap", cache_dir=False)
    assert log.channels[0].schema_name == "test_msgs/BasicTypes"
    assert log.decoder("topic1").fast
    assert len(log.arrays("topic1")["int32_value"]) == 5


def test_wrong_encoding_is_named_and_nothing_else_lost(rosbag2_dir: Path) -> None:
    p = rosbag2_dir / "rosbag2_tests/resources/mcap/wrong_rmw_test/wrong_rmw_test_0.mcap"
    log = open_log(p, cache_dir=False)
    assert [(c.topic, c.count) for c in log.channels] == [("/test_topic", 3), ("/array_topic", 4)]
    with pytest.raises(IngestError) as ei:
        log.arrays("/test_topic")
    msg = str(ei.value)
    assert str(p) in msg and "/test_topic" in msg and "wrong_format" in msg
    assert len(log.log_times("/array_topic")) == 4  # timing of every message is still there
