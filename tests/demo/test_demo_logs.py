"""The demo logs: they decode (mcap-ros2-support and rosbags) to exactly what the simulator
produced, carry their metadata and config, and show the damped least-squares trade-off.

Metrics here are plain numpy on the decoded arrays, not the check-in's reducers.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages

from analysis.demo.mcapio import DIAGNOSTICS_TOPIC, TOPICS, run_metadata, time_ns, topic_columns
from analysis.demo.robot import BREVE_URDF
from analysis.demo.simulate import simulate_run

SAFETY_FLOOR = 0.025


def decode_topic(path: Path, topic: str) -> tuple[np.ndarray, list]:
    times, msgs = [], []
    for m in read_ros2_messages(str(path), topics=[topic]):
        times.append(m.log_time_ns)
        msgs.append(m.ros_msg)
    return np.array(times), msgs


def field_array(msgs: list, name: str) -> np.ndarray:
    out = []
    for msg in msgs:
        value = msg
        for part in name.split("."):
            value = getattr(value, part)
        out.append(value)
    return np.asarray(out, dtype=float)


def window_metrics(ee, ee_ref, s_min_j, reach, in_fov, z_b, phase) -> dict[str, float]:
    op = phase == 1
    pe = np.linalg.norm(ee - ee_ref, axis=1)[op]
    return {"pe_p99": np.percentile(pe, 99), "pe_median": np.median(pe), "s_min_J_min": s_min_j[op].min(),
            "frac_below": np.mean(s_min_j[op] < SAFETY_FLOOR), "reach_p99": np.percentile(reach[op], 99),
            "coverage": np.mean(in_fov[op]), "z_b_p99": np.percentile(z_b[op], 99)}


@pytest.fixture(scope="module")
def decoded(regime_runs):
    """variant -> metrics computed from the decoded MCAP (phase held from the 10 Hz topic)."""
    out = {}
    for variant, (_, _, path) in regime_runs.items():
        t_ee, ee_msgs = decode_topic(path, "/breve/ee")
        t_w, w_msgs = decode_topic(path, "/breve/witness")
        _, base_msgs = decode_topic(path, "/breve/base")
        t_ph, ph_msgs = decode_topic(path, "/breve/mission/phase")
        assert np.array_equal(t_ee, t_w)
        idx = np.searchsorted(t_ph, t_ee, side="right") - 1
        phase = field_array(ph_msgs, "phase")[idx]
        out[variant] = window_metrics(field_array(ee_msgs, "position"), field_array(ee_msgs, "position_ref"),
                                      field_array(w_msgs, "s_min_j"), field_array(ee_msgs, "reach"),
                                      field_array(ee_msgs, "target_in_fov"), field_array(base_msgs, "z_b"), phase)
    return out


def test_every_fixed_topic_decodes_to_the_simulated_values(regime_runs):
    _, result, path = regime_runs["low_onset"]
    expected = topic_columns(result)
    t_expected = time_ns(result)
    for topic, cols in expected.items():
        t, msgs = decode_topic(path, topic)
        assert np.array_equal(t, t_expected), topic
        assert np.array_equal(field_array(msgs, "stamp.sec") * 1_000_000_000 + field_array(msgs, "stamp.nanosec"), t)
        for name, col in cols.items():
            np.testing.assert_array_equal(field_array(msgs, name), np.asarray(col, dtype=float), err_msg=f"{topic} {name}")


def test_logs_decode_with_rosbags_from_the_embedded_schemas(regime_runs, rosbags_store):
    _, result, path = regime_runs["incumbent"]
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        channels = {c.id: c for c in summary.channels.values()}
        stores = {}
        seen = {}
        for schema, channel, message in reader.iter_messages(topics=["/breve/state", "/breve/mission/phase"]):
            if schema.name not in stores:
                assert schemas[channel.schema_id].encoding == "ros2msg"
                stores[schema.name] = rosbags_store(schema.name, schema.data.decode())
            obj = stores[schema.name].deserialize_cdr(message.data, schema.name)
            seen.setdefault(channel.topic, []).append(obj)
    q = np.array([m.q for m in seen["/breve/state"]])
    np.testing.assert_array_equal(q, result.arrays["q"])
    np.testing.assert_array_equal(np.array([m.v_cmd for m in seen["/breve/state"]]), result.arrays["v_cmd"])
    names = {m.name for m in seen["/breve/mission/phase"]}
    assert names == {"approach", "operational", "retreat"}
    assert {c.message_encoding for c in channels.values()} == {"cdr", "json"}


def test_container_zstd_chunks_index_metadata_attachment(regime_runs):
    spec, result, path = regime_runs["low_onset_off"]
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    for topic in TOPICS:
        if topic != "/breve/mission/phase":
            assert counts[topic] == result.n
    duration = result.n / result.mission.rate
    assert counts["/breve/mission/phase"] >= 10 * duration
    assert counts[DIAGNOSTICS_TOPIC] == int(duration)
    run = meta["breve_run"]
    assert run == run_metadata(spec)
    assert (run["variant"], run["seed"], run["targeting"], run["campaign"]) == ("low_onset_off", "0", "off", "demo")
    params = json.loads(run["params"])
    assert params["controller.base.gamma_regularization.floor"] == 0.020
    assert params["mission.targeting"] is False
    assert attachments["config.yaml"].media_type == "application/yaml"
    cfg = yaml.safe_load(attachments["config.yaml"].data)
    assert cfg["controller"]["base"]["gamma_regularization"]["floor"] == 0.020
    assert cfg["mission"]["rate"] == result.mission.rate


def test_diagnostics_are_json_at_one_hertz(regime_runs):
    _, result, path = regime_runs["incumbent"]
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        recs = [(m.log_time, json.loads(m.data), s) for s, _, m in reader.iter_messages(topics=[DIAGNOSTICS_TOPIC])]
    assert recs[0][2].encoding == "jsonschema"
    schema = json.loads(recs[0][2].data)
    times = np.array([r[0] for r in recs]) / 1e9
    np.testing.assert_allclose(np.diff(times), 1.0)
    tiers = np.bincount(result.arrays["tier"], minlength=3)
    total = {k: sum(r[1]["tier_counts"][k] for r in recs) for k in ("exact", "tikhonov", "hold")}
    assert [total["exact"], total["tikhonov"], total["hold"]] == tiers.tolist()
    for _, rec, _ in recs:
        assert set(schema["required"]) <= set(rec)


def test_logged_witnesses_and_com_match_pinocchio_on_logged_q(regime_runs):
    """p_c and s_min_G recomputed from the logged q with Pinocchio directly (not analysis.robot)."""
    _, result, path = regime_runs["low_onset"]
    model = pin.buildModelFromUrdf(str(BREVE_URDF), pin.JointModelFreeFlyer())
    data = model.createData()
    _, state = decode_topic(path, "/breve/state")
    _, com = decode_topic(path, "/breve/com")
    _, wit = decode_topic(path, "/breve/witness")
    for k in range(0, len(state), 97):
        q = np.asarray(state[k].q)
        pc = pin.centerOfMass(model, data, q)
        np.testing.assert_allclose(com[k].p_c, pc, atol=1e-12)
        Jc = pin.jacobianCenterOfMass(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        Je = pin.getFrameJacobian(model, data, model.getFrameId("camera"), pin.LOCAL_WORLD_ALIGNED)
        Jo = Je.copy()
        Jo[:3] -= Jc
        G = np.vstack([Jc, np.eye(13)[3:6], Jo])
        assert wit[k].s_min_g == pytest.approx(np.linalg.svd(G, compute_uv=False)[-1], rel=1e-9, abs=1e-12)
        assert wit[k].s_min_j == pytest.approx(np.linalg.svd(Jo[:, 6:], compute_uv=False)[-1], rel=1e-9, abs=1e-12)


def test_targeting_on_low_onset_trades_conditioning_for_tracking(decoded):
    """Seed 0 at 25 Hz (tests/demo/test_demo_story.py holds every number at the shipped rate and seeds)."""
    inc, low = decoded["incumbent"], decoded["low_onset"]
    assert low["pe_p99"] < 0.75 * inc["pe_p99"] and low["pe_median"] < 0.75 * inc["pe_median"]
    assert low["s_min_J_min"] * 1000 <= inc["s_min_J_min"]
    assert low["frac_below"] >= 0.80 and inc["frac_below"] == 0.0
    assert low["reach_p99"] > inc["reach_p99"] + 0.04
    assert low["coverage"] < 0.99 <= inc["coverage"]


def _window_joints(path: Path) -> np.ndarray:
    """The arm's joint angles (n, 7) over the operational window, from the logged state."""
    t_state, state = decode_topic(path, "/breve/state")
    t_ph, ph = decode_topic(path, "/breve/mission/phase")
    phase = field_array(ph, "phase")[np.searchsorted(t_ph, t_state, side="right") - 1]
    return field_array(state, "q")[phase == 1, 7:]


WRIST_LIMIT = 2.094395  # joint6, the wrist pitch, in the URDF


def test_targeting_on_the_low_onset_straightens_the_arm_against_the_wrist_limit(regime_runs):
    """The mechanism, from the logged joints: the station is beyond what the arm reaches while
    the camera looks back at the target; the low onset straightens the elbow (the reach
    singularity) and the wrist pitch sits at its limit, so the camera cannot look back far
    enough. The incumbent's damped arm stays bent, and its wrist keeps some range."""
    low = _window_joints(regime_runs["low_onset"][2])
    inc = _window_joints(regime_runs["incumbent"][2])
    assert np.degrees(np.abs(low[:, 3]).min()) < 0.5                 # the elbow goes straight
    assert np.mean(low[:, 5] >= WRIST_LIMIT - 1e-3) > 0.9            # the wrist at its limit
    assert np.degrees(inc[:, 3].min()) > 30.0                        # the incumbent's elbow stays bent
    assert np.mean(inc[:, 5] >= WRIST_LIMIT - 1e-3) < 0.25


def test_targeting_off_the_incumbent_lingers_where_shoulder_and_wrist_rolls_line_up(regime_runs, decoded):
    """Off, the wrist pitch has no task: from the stowed pose (shoulder and wrist pitch near
    zero, so joint 1 lines up with 3 and joint 5 with 7) the damped incumbent deploys slowly and
    stays near that alignment, a rank loss of J_oplus that has nothing to do with reach; the low
    onset deploys quickly and passes it."""
    near = {}
    for variant in ("incumbent_off", "low_onset_off"):
        q = _window_joints(regime_runs[variant][2])
        near[variant] = np.mean(np.hypot(q[:, 1], q[:, 5]) < np.radians(12.0))
        assert np.degrees(np.abs(q[:, 3]).min()) > 30.0, variant       # no reach singularity off
    assert near["incumbent_off"] > 0.5 > 0.3 > near["low_onset_off"]
    assert decoded["incumbent_off"]["frac_below"] >= 0.30 and decoded["low_onset_off"]["frac_below"] <= 0.10
    assert decoded["low_onset_off"]["pe_median"] < decoded["incumbent_off"]["pe_median"]


def _low_onset_window(demo_campaign, **overrides) -> dict[str, float]:
    params = {**demo_campaign.params("low_onset"), "mission.rate": 25.0, **overrides}
    a = simulate_run(params, 0).arrays
    m = window_metrics(a["ee_position"], a["ee_position_ref"], a["s_min_j"], a["reach"], a["target_in_fov"],
                       a["z_b"], a["phase"])
    m["wrist_at_limit"] = float(np.mean(a["q"][a["phase"] == 1, 12] >= WRIST_LIMIT - 1e-3))
    return m


def test_control_a_station_within_reach_and_the_low_onset_does_not_collapse(demo_campaign):
    """Control experiment: the camera station 0.33 m from the shoulder (within what the arm
    reaches with the camera looking back) and the low onset tracks to 2 cm without collapsing:
    the collapse comes from the station being out of reach."""
    m = _low_onset_window(demo_campaign, **{"mission.ee_offset": [1.04, 0.0, -0.185]})
    assert m["s_min_J_min"] > 2 * SAFETY_FLOOR and m["frac_below"] == 0.0
    assert m["pe_median"] < 0.02


def test_control_a_target_the_wrist_can_face_and_the_low_onset_keeps_it(demo_campaign):
    """Control experiment: the target moved so the camera looks across the arm (90 degrees from
    its line, within the wrist's range): the low onset still flies into the singularity, but
    its wrist never reaches its limit and the camera keeps the target."""
    m = _low_onset_window(demo_campaign, **{"mission.target": [1.031, -0.25, -0.499]})
    assert m["frac_below"] >= 0.80
    assert m["wrist_at_limit"] == 0.0 and m["coverage"] > 0.95


def test_decoded_metrics_equal_metrics_of_the_simulated_arrays(decoded, regime_runs):
    _, result, _ = regime_runs["low_onset"]
    a = result.arrays
    direct = window_metrics(a["ee_position"], a["ee_position_ref"], a["s_min_j"], a["reach"],
                            a["target_in_fov"], a["z_b"], a["phase"])
    for key, value in direct.items():
        assert decoded["low_onset"][key] == pytest.approx(value, rel=1e-12, abs=0), key
