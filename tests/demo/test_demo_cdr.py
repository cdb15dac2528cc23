"""CDR layout and schema text of the demo messages, checked against rosbags and by hand."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from analysis.demo import cdr

TYPES = ["RobotState", "ComState", "BaseState", "EeState", "Witness", "MissionPhase"]


def test_schema_text_is_rosbag2_concatenated_form():
    msg = cdr.load_msg("EeState")
    text = msg.schema_text
    assert text.startswith(msg.text.rstrip("\n") + "\n")
    sep = "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    assert text.endswith(sep)
    assert msg.dependencies == ["builtin_interfaces/Time"]


def test_ee_state_offsets_follow_cdr_alignment_by_hand():
    # stamp: sec @0, nanosec @4; position @8 (24 B), orientation @32 (32 B), position_ref @64,
    # target @88, camera_angle @112, target_in_fov @120 (1 B), reach aligned to 8 -> @128, end 136.
    dt = cdr.load_msg("EeState").dtype()
    rel = {name: dt.fields[name][1] - 4 for name in dt.names if name != "_cdr_header"}
    assert rel == {"stamp.sec": 0, "stamp.nanosec": 4, "position": 8, "orientation": 32, "position_ref": 64,
                   "target": 88, "camera_angle": 112, "target_in_fov": 120, "reach": 128}
    assert dt.itemsize == 4 + 136


def test_witness_tier_is_last_byte_without_tail_padding():
    dt = cdr.load_msg("Witness").dtype()
    assert dt.fields["tier"][1] == 4 + 8 + 6 * 8
    assert dt.itemsize == 4 + 8 + 6 * 8 + 1


@pytest.mark.parametrize("name", [t for t in TYPES if t != "MissionPhase"])
def test_batch_encoding_decodes_with_rosbags(name, rosbags_store):
    msg = cdr.load_msg(name)
    rng = np.random.default_rng(7)
    n = 5
    cols = {}
    for f in cdr.leaves(msg):
        shape = (n,) if f.count is None else (n, f.count)
        if f.type == "float64":
            cols[f.name] = rng.standard_normal(shape)
        elif f.type == "bool":
            cols[f.name] = rng.integers(0, 2, shape)
        else:
            cols[f.name] = rng.integers(0, 200, shape)
    payloads = cdr.encode_batch(msg.name, cols, n)
    store = rosbags_store(msg.name, msg.schema_text)
    for i, raw in enumerate(payloads):
        assert raw[:4] == b"\x00\x01\x00\x00"
        obj = store.deserialize_cdr(raw, msg.name)
        for f in cdr.leaves(msg):
            value = obj
            for part in f.name.split("."):
                value = getattr(value, part)
            np.testing.assert_array_equal(np.asarray(value, dtype=float), np.asarray(cols[f.name][i], dtype=float))


def test_single_message_encoding_with_string_by_hand_and_rosbags(rosbags_store):
    raw = cdr.encode_message("MissionPhase", {"stamp.sec": 3, "stamp.nanosec": 250, "phase": 1, "name": "operational"})
    body = b"operational\x00"
    # sec, nanosec, phase (uint8) @8, 3 pad bytes, string length @12, bytes @16
    expected = b"\x00\x01\x00\x00" + struct.pack("<iIB", 3, 250, 1) + b"\x00" * 3 + struct.pack("<I", len(body)) + body
    assert raw == expected
    msg = cdr.load_msg("MissionPhase")
    obj = rosbags_store(msg.name, msg.schema_text).deserialize_cdr(raw, msg.name)
    assert (obj.stamp.sec, obj.stamp.nanosec, obj.phase, obj.name) == (3, 250, 1, "operational")
    assert msg.constants == {"APPROACH": 0, "OPERATIONAL": 1, "RETREAT": 2}


def test_fixed_and_single_encoders_agree():
    cols = {"stamp.sec": np.array([1]), "stamp.nanosec": np.array([2]), "s_min_j": [0.1], "cond_j": [2.0],
            "s_min_g": [0.3], "cond_g": [np.inf], "lambda_j": [0.0], "lambda_g": [1e-4], "tier": [2]}
    batch = cdr.encode_batch("Witness", cols, 1)[0]
    single = cdr.encode_message("Witness", {k: np.asarray(v)[0] for k, v in cols.items()})
    assert batch == single


def test_errors_name_the_message_and_field():
    with pytest.raises(cdr.MsgError, match="Witness: missing column for field tier"):
        cdr.encode_batch("Witness", {"stamp.sec": [0], "stamp.nanosec": [0], "s_min_j": [0], "cond_j": [0],
                                     "s_min_g": [0], "cond_g": [0], "lambda_j": [0], "lambda_g": [0]}, 1)
    with pytest.raises(cdr.MsgError, match="not fixed-size"):
        cdr.load_msg("MissionPhase").dtype()
    with pytest.raises(cdr.MsgError, match="NoSuchType.msg"):
        cdr.load_msg("NoSuchType")
    with pytest.raises(cdr.MsgError, match=r"x\.msg:2: not a field declaration"):
        cdr.parse_msg("float64 a\nthis is not a field!\n", "p/msg/X", "x.msg")
