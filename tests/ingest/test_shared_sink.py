"""Topics sharing one fixed-layout decoder are decoded through one sink and split back: the
columns and the damage equal those of each topic decoded alone (issue 25's info timing: 59,000
channels of one schema cost one decode per channel before)."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from analysis.ingest import open_log
from analysis.ingest.info import describe


def _log(path: Path, helpers, n_topics: int = 40, n: int = 60) -> Path:
    """``n_topics`` channels of one schema, interleaved, several small chunks, two channels on
    one topic, out-of-order times on one, and a short (undecodable) payload on /t7."""
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=2048, compression=CompressionType.ZSTD)
        w.start()
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", helpers.COUNTER_DEF.encode())
        cids = [w.register_channel(f"/t{i}", "cdr", sid) for i in range(n_topics)]
        cids.append(w.register_channel("/t3", "cdr", sid))  # a second channel of /t3
        for k in range(n):
            for j, cid in enumerate(cids):
                t = k * 1000 + j if j != 5 else (n - k) * 1000  # /t5 logged backwards
                data = helpers.counter_payload(k * 100 + j)
                if j == 7 and k == 11:
                    data = data[:6]
                w.add_message(cid, log_time=t, data=data, publish_time=t)
        w.finish()
    return path


def test_shared_sink_equals_each_topic_alone(tmp_path: Path, helpers) -> None:
    p = _log(tmp_path / "many.mcap", helpers)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        together = open_log(p, cache_dir=False)
        got = together.read_each(None)
        for topic in together.topics:
            alone = open_log(p, cache_dir=False)
            want = alone.arrays(topic)
            assert set(got[topic]) == set(want)
            for k in want:
                np.testing.assert_array_equal(got[topic][k], want[k], err_msg=f"{topic} {k}")
            mine = sorted((d.kind, d.count) for d in alone.damage if topic in d.topics)
            assert sorted((d.kind, d.count) for d in together.damage if d.topics == (topic,)) == mine
    assert len(got["/t3"]["log_time_ns"]) == 120 and len(got["/t7"]["log_time_ns"]) == 59
    assert np.all(np.diff(got["/t5"]["log_time_ns"]) > 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = describe(open_log(p, cache_dir=False))
    bad = [c for c in d["channels"] if not c["decoded"]]
    assert [c["topic"] for c in bad] == ["/t7"] and "1 of 60" in bad[0]["error"]
