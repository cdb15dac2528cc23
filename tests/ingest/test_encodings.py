"""JSON and protobuf channels, field selection, frames."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import orjson
import pytest
from mcap.writer import Writer

from analysis.ingest import open_log
from analysis.ingest.errors import IngestError


def _json_log(path: Path, rows: list[dict], schema: dict | None) -> Path:
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1024)
        w.start()
        sid = w.register_schema("Diag", "jsonschema", orjson.dumps(schema)) if schema else 0
        ch = w.register_channel("/diag", "json", sid)
        for i, r in enumerate(rows):
            w.add_message(ch, log_time=10 * i, data=orjson.dumps(r), publish_time=10 * i)
        w.finish()
    return path


def test_json_columns_equal_inputs(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    rows = [{"step": {"dt": float(rng.random()), "n": i}, "label": f"s{i}", "counts": [i, i + 1, i + 2],
             "ragged": list(range(i % 4)), "ok": bool(i % 2)} for i in range(300)]
    schema = {"type": "object", "properties": {"step": {"type": "object", "properties": {"dt": {"type": "number"}, "n": {"type": "integer"}}},
                                                "label": {"type": "string"}, "counts": {"type": "array"}, "ragged": {"type": "array"},
                                                "ok": {"type": "boolean"}}}
    log = open_log(_json_log(tmp_path / "j.mcap", rows, schema), cache_dir=False)
    assert log.fields("/diag") == ["step.dt", "step.n", "label", "counts", "ragged", "ok"]
    a = log.arrays("/diag")
    np.testing.assert_array_equal(a["step.dt"], [r["step"]["dt"] for r in rows])
    np.testing.assert_array_equal(a["step.n"], np.arange(300))
    assert a["step.n"].dtype == np.int64 and a["ok"].dtype == bool
    assert list(a["label"]) == [r["label"] for r in rows]
    assert a["counts"].shape == (300, 3)
    assert [list(x) for x in a["ragged"]] == [r["ragged"] for r in rows]
    sel = log.arrays("/diag", ["step"])
    assert set(sel) == {"log_time_ns", "step.dt", "step.n"}
    df = log.frame("/diag", ["counts", "label"])
    assert list(df.columns) == ["log_time_ns", "counts[0]", "counts[1]", "counts[2]", "label"]
    np.testing.assert_array_equal(df["counts[2]"].to_numpy(), np.arange(300) + 2)


def test_json_without_schema(tmp_path: Path) -> None:
    rows = [{"a": i, "b": {"c": i * 2.0}} for i in range(10)]
    log = open_log(_json_log(tmp_path / "j.mcap", rows, None), cache_dir=False)
    a = log.arrays("/diag", "b")
    np.testing.assert_array_equal(a["b.c"], np.arange(10) * 2.0)


def _proto_class():
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fdp = descriptor_pb2.FileDescriptorProto(name="breve_test.proto", package="breve_test", syntax="proto3")
    vec = fdp.message_type.add(name="Vec")
    for i, n in enumerate(["x", "y"], 1):
        vec.field.add(name=n, number=i, type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE, label=1)
    st = fdp.message_type.add(name="State")
    F = descriptor_pb2.FieldDescriptorProto
    st.field.add(name="stamp", number=1, type=F.TYPE_INT64, label=F.LABEL_OPTIONAL)
    st.field.add(name="pos", number=2, type=F.TYPE_MESSAGE, type_name=".breve_test.Vec", label=F.LABEL_OPTIONAL)
    st.field.add(name="q", number=3, type=F.TYPE_DOUBLE, label=F.LABEL_REPEATED)
    st.field.add(name="label", number=4, type=F.TYPE_STRING, label=F.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("breve_test.State"))


def test_protobuf_columns_equal_inputs(tmp_path: Path) -> None:
    from mcap_protobuf.writer import Writer as PbWriter

    State = _proto_class()
    rng = np.random.default_rng(9)
    msgs = [State(stamp=i * 7, pos={"x": float(rng.normal()), "y": float(i)}, q=list(rng.normal(size=4)), label=f"m{i}") for i in range(100)]
    p = tmp_path / "pb.mcap"
    with open(p, "wb") as fh:
        w = PbWriter(fh)
        for i, m in enumerate(msgs):
            w.write_message("/pb", m, log_time=i, publish_time=i)
        w.finish()
    log = open_log(p, cache_dir=False)
    a = log.arrays("/pb")
    np.testing.assert_array_equal(a["stamp"], [m.stamp for m in msgs])
    np.testing.assert_array_equal(a["pos.x"], [m.pos.x for m in msgs])
    np.testing.assert_array_equal(a["q"], np.array([list(m.q) for m in msgs]))
    assert list(a["label"]) == [m.label for m in msgs]


def test_unknown_topic_and_field_name_the_nearest(counter_log: Path) -> None:
    log = open_log(counter_log, cache_dir=False)
    with pytest.raises(IngestError, match=r"no topic '/countr'.*nearest: /counter"):
        log.arrays("/countr")
    with pytest.raises(IngestError) as ei:
        log.arrays("/counter", ["stamp.secs"])
    msg = str(ei.value)
    assert str(counter_log) in msg and "/counter" in msg and "stamp.sec" in msg
    a = log.arrays("/counter", ["stamp", "value"])
    assert list(a) == ["log_time_ns", "stamp.sec", "stamp.nanosec", "value"]
    np.testing.assert_array_equal(a["stamp.nanosec"], (np.arange(2000) % 1000) * 1_000_000)


def test_frame_fixed_arrays_as_indexed_columns(tmp_path: Path, helpers) -> None:
    import struct

    text = helpers.demo_schema("ComState")
    p = tmp_path / "com.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("breve_msgs/msg/ComState", "ros2msg", text.encode())
        ch = w.register_channel("/breve/com", "cdr", sid)
        for i in range(20):
            vals = [i + 0.1 * j for j in range(12)]
            w.add_message(ch, log_time=i, publish_time=i, data=b"\x00\x01\x00\x00" + struct.pack("<iI12d", i, 0, *vals))
        w.finish()
    df = open_log(p, cache_dir=False).frame("/breve/com", ["p_c", "v_c"])
    assert list(df.columns) == ["log_time_ns", "p_c[0]", "p_c[1]", "p_c[2]", "v_c[0]", "v_c[1]", "v_c[2]"]
    np.testing.assert_allclose(df["v_c[1]"].to_numpy(), np.arange(20) + 0.7)
    assert df["log_time_ns"].dtype == np.int64
