"""ROS 2 CDR: fast and general paths against the writer's inputs, mcap-ros2-support and rosbags."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer
from mcap_ros2.writer import Writer as Ros2Writer

from analysis.ingest import open_log
from analysis.ingest.cdr import fixed_layout
from analysis.ingest.ros2msg import SchemaError, is_fixed, parse_schema

DEMO = ["RobotState", "ComState", "BaseState", "EeState", "Witness", "MissionPhase"]


def _random_msg(defs, typ: str, rng: np.random.Generator) -> dict:
    out = {}
    for f in defs[typ].fields:
        def one(t: str):
            if t == "bool":
                return bool(rng.integers(2))
            if t.startswith("float"):
                return float(np.float32(rng.normal())) if t == "float32" else float(rng.normal())
            if t == "string":
                return "".join(rng.choice(list("abcXYZ _é"), int(rng.integers(0, 12))))
            if t in ("uint8", "byte", "char"):
                return int(rng.integers(0, 256))
            if t.startswith("int") or t.startswith("uint"):
                bits = int(t.lstrip("uint"))
                lo, hi = (0, 2**bits) if t.startswith("u") else (-(2 ** (bits - 1)), 2 ** (bits - 1))
                return int(rng.integers(lo, hi, dtype=np.int64 if bits < 64 else np.uint64 if lo == 0 else np.int64)) if bits < 64 else int(rng.integers(-(2**62), 2**62))
            return _random_msg(defs, t, rng)
        if f.array is None:
            out[f.name] = one(f.type)
        else:
            n = f.array if f.array >= 0 else int(rng.integers(0, (f.bound or 5) + 1))
            vals = [one(f.type) for _ in range(n)]
            out[f.name] = bytes(vals) if f.type in ("uint8", "byte") else vals
    return out


def _flat(msg: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in msg.items():
        if isinstance(v, dict):
            out.update(_flat(v, prefix + k + "."))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            sub = [_flat(x) for x in v]
            for sk in sub[0]:
                out[f"{prefix}{k}.{sk}"] = [s[sk] for s in sub]
        else:
            out[prefix + k] = v
    return out


def _write_ros2(path: Path, schema_name: str, text: str, msgs: list[dict], topic: str = "/t", chunk_size: int = 2048) -> None:
    with open(path, "wb") as fh:
        w = Ros2Writer(fh, chunk_size=chunk_size)
        schema = w.register_msgdef(schema_name, text)
        for i, m in enumerate(msgs):
            w.write_message(topic, schema, m, log_time=1000 + i, publish_time=1000 + i, sequence=i)
        w.finish()


def _assert_matches(cols: dict, msgs: list[dict]) -> None:
    flat = [_flat(m) for m in msgs]
    keys = [k for k in dict.fromkeys(k for f in flat for k in f) if k in cols or not any(c.startswith(k + ".") for c in cols)]
    for key in keys:
        got = cols[key]
        for i, f in enumerate(flat):
            want = f.get(key, [])  # a leaf under an empty sequence of messages
            g = got[i]
            if isinstance(want, bytes):
                want = list(want)
            if isinstance(want, float) or (isinstance(want, list) and want and isinstance(want[0], float)):
                np.testing.assert_allclose(np.asarray(g, float), np.asarray(want, float), rtol=1e-6, err_msg=key)
            elif isinstance(want, list):
                assert list(np.asarray(g).tolist() if not isinstance(g, list) else g) == want, key
            else:
                assert g == want, (key, i, g, want)


@pytest.mark.parametrize("name", DEMO)
def test_demo_types_decode_to_writer_inputs(tmp_path: Path, helpers, name: str) -> None:
    text = helpers.demo_schema(name)
    defs = parse_schema(f"breve_msgs/msg/{name}", text)
    rng = np.random.default_rng(hash(name) % 2**32)
    msgs = [_random_msg(defs, f"breve_msgs/{name}", rng) for _ in range(300)]
    p = tmp_path / f"{name}.mcap"
    _write_ros2(p, f"breve_msgs/msg/{name}", text, msgs)
    log = open_log(p, cache_dir=False)
    assert log.decoder("/t").fast == (name != "MissionPhase")
    cols = log.arrays("/t")
    assert len(cols["log_time_ns"]) == 300
    np.testing.assert_array_equal(cols["log_time_ns"], 1000 + np.arange(300))
    _assert_matches(cols, msgs)


VARIABLE = """\
std_msgs/Header header
string name
float64[] samples
int32[<=4] bounded
uint8[] blob
string[] tags
Point[2] corners
Point[] path
float32[3] gain
bool flag
int16 LIMIT=-7
string GREETING=hi # not a comment
float64 scale 1.5
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: test_msgs/Point
float64 x
float64 y
uint8 id
"""


def test_variable_type_matches_writer_mcap_ros2_and_rosbags(tmp_path: Path) -> None:
    from mcap_ros2.reader import read_ros2_messages

    defs = parse_schema("test_msgs/msg/Variable", VARIABLE)
    assert defs["test_msgs/Variable"].constants == {"LIMIT": -7, "GREETING": "hi # not a comment"}
    assert not is_fixed(defs, "test_msgs/Variable")
    rng = np.random.default_rng(7)
    msgs = [_random_msg(defs, "test_msgs/Variable", rng) for _ in range(200)]
    p = tmp_path / "var.mcap"
    _write_ros2(p, "test_msgs/msg/Variable", VARIABLE, msgs)
    cols = open_log(p, cache_dir=False).arrays("/t")
    _assert_matches(cols, msgs)
    assert cols["corners.x"].shape == (200, 2)
    assert cols["gain"].shape == (200, 3) and cols["gain"].dtype == np.float32
    # ragged sequence: one 1-D array per row
    assert cols["samples"].dtype == object and cols["samples"][0].dtype == np.float64
    # second, independent decoder: mcap-ros2-support
    ref = [m.ros_msg for m in read_ros2_messages(str(p))]
    assert [r.name for r in ref] == list(cols["name"])
    assert [list(r.path) and [q.x for q in r.path] for r in ref] == [list(x) if len(x) else [] for x in cols["path.x"]]


def test_general_path_equals_rosbags_deserialize(tmp_path: Path) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("float64 x\nfloat64 y\nuint8 id\n", "test_msgs/msg/Point"))
    body = VARIABLE.split("=" * 80)[0].replace("Point", "test_msgs/Point")
    store.register(get_types_from_msg(body, "test_msgs/msg/Variable"))
    defs = parse_schema("test_msgs/msg/Variable", VARIABLE)
    rng = np.random.default_rng(3)
    msgs = [_random_msg(defs, "test_msgs/Variable", rng) for _ in range(50)]
    p = tmp_path / "var.mcap"
    _write_ros2(p, "test_msgs/msg/Variable", VARIABLE, msgs)
    from mcap.reader import make_reader

    with open(p, "rb") as fh:
        raws = [m.data for _, _, m in make_reader(fh).iter_messages()]
    ref = [store.deserialize_cdr(r, "test_msgs/msg/Variable") for r in raws]
    cols = open_log(p, cache_dir=False).arrays("/t")
    np.testing.assert_array_equal(cols["header.stamp.sec"], [r.header.stamp.sec for r in ref])
    for i, r in enumerate(ref):
        np.testing.assert_array_equal(cols["samples"][i], r.samples)
        np.testing.assert_array_equal(cols["blob"][i], r.blob)
        assert list(cols["tags"][i]) == list(r.tags)
        np.testing.assert_array_equal(cols["path.y"][i], [q.y for q in r.path])


def _write_raw(path: Path, schema_name: str, text: str, payloads: list[bytes]) -> None:
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=4096)
        w.start()
        sid = w.register_schema(schema_name, "ros2msg", text.encode())
        ch = w.register_channel("/t", "cdr", sid)
        for i, d in enumerate(payloads):
            w.add_message(ch, log_time=i, data=d, publish_time=i)
        w.finish()


@pytest.mark.parametrize("little", [True, False])
def test_big_and_little_endian_fixed_and_variable(tmp_path: Path, helpers, little: bool) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    text = (helpers.demo_schema("EeState"))
    store.register(get_types_from_msg(text.split("=" * 80)[0], "breve_msgs/msg/EeState"))
    cls = store.types["breve_msgs/msg/EeState"]
    Time = store.types["builtin_interfaces/msg/Time"]
    rng = np.random.default_rng(11)
    msgs = [cls(stamp=Time(sec=i, nanosec=7 * i), position=rng.normal(size=3), orientation=rng.normal(size=4),
                position_ref=rng.normal(size=3), target=rng.normal(size=3), camera_angle=float(rng.normal()),
                target_in_fov=bool(i % 3), reach=float(i)) for i in range(120)]
    payloads = [bytes(store.serialize_cdr(m, "breve_msgs/msg/EeState", little_endian=little)) for m in msgs]
    assert payloads[0][1] == (1 if little else 0)
    p = tmp_path / "ee.mcap"
    _write_raw(p, "breve_msgs/msg/EeState", text, payloads)
    log = open_log(p, cache_dir=False)
    assert log.decoder("/t").fast
    cols = log.arrays("/t")
    np.testing.assert_array_equal(cols["position"], np.array([m.position for m in msgs]))
    np.testing.assert_array_equal(cols["target_in_fov"], [m.target_in_fov for m in msgs])
    np.testing.assert_array_equal(cols["stamp.nanosec"], 7 * np.arange(120))
    assert cols["position"].dtype == np.float64 and cols["position"].dtype.isnative
    # the same messages through the general path (a string makes the type variable)
    ptext = helpers.demo_schema("MissionPhase")
    store.register(get_types_from_msg(ptext.split("=" * 80)[0], "breve_msgs/msg/MissionPhase"))
    P = store.types["breve_msgs/msg/MissionPhase"]
    pm = [P(stamp=Time(sec=i, nanosec=0), phase=i % 3, name=["approach", "operational", "retreat"][i % 3]) for i in range(30)]
    p2 = tmp_path / "ph.mcap"
    _write_raw(p2, "breve_msgs/msg/MissionPhase", ptext, [bytes(store.serialize_cdr(m, "breve_msgs/msg/MissionPhase", little_endian=little)) for m in pm])
    c2 = open_log(p2, cache_dir=False).arrays("/t")
    assert list(c2["name"]) == [m.name for m in pm]
    np.testing.assert_array_equal(c2["phase"], [m.phase for m in pm])


def test_fixed_layout_alignment_by_hand() -> None:
    """uint8 then float64: 7 bytes of padding; Time then uint32 then float64: pad 4."""
    defs = parse_schema("a/msg/A", "uint8 a\nfloat64 b\nbuiltin_interfaces/Time t\nuint16 c\nfloat64[2] d\n")
    lay = fixed_layout(defs, "a/A")
    assert lay.offsets == [0, 8, 16, 20, 24, 32]
    assert lay.size == 48


def test_schema_errors_are_clear() -> None:
    with pytest.raises(SchemaError, match="defined nowhere"):
        parse_schema("a/msg/A", "Missing thing\n", "f.mcap: channel /x")
    with pytest.raises(SchemaError, match="cannot parse"):
        parse_schema("a/msg/A", "float64\n", "f.mcap: channel /x")


def test_constants_and_quoted_defaults_parse(rosbag2_dir: Path) -> None:
    from mcap.reader import make_reader

    p = rosbag2_dir / "rosbag2_py/test/resources/mcap/convert_b/rewriter_b_0.mcap"
    with open(p, "rb") as fh:
        s = make_reader(fh).get_summary()
    sc = next(x for x in s.schemas.values() if x.name.endswith("Strings"))
    d = parse_schema(sc.name, sc.data.decode())["test_msgs/Strings"]
    defaults = {f.name: f.default for f in d.fields}
    assert defaults["string_value_default1"] == "Hello world!"
    assert defaults["string_value_default3"] == 'Hello"world!'
    assert defaults["string_value_default4"] == "Hello'world!"
    assert defaults["bounded_string_value_default5"] == 'Hello"world!'
    assert d.constants == {"STRING_CONST": "Hello world!"}
    w = parse_schema("breve_msgs/msg/Witness", (Path(__file__).parents[2] / "analysis/demo/msgs/breve_msgs/msg/Witness.msg").read_text()
                     + "\n" + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")["breve_msgs/Witness"]
    assert w.constants == {"TIER_EXACT": 0, "TIER_TIKHONOV": 1, "TIER_HOLD": 2}
