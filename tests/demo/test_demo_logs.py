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
    inc, low = decoded["incumbent"], decoded["low_onset"]
    assert low["pe_p99"] < inc["pe_p99"] or low["pe_median"] < inc["pe_median"]
    assert low["s_min_J_min"] * 100 <= inc["s_min_J_min"]
    assert low["frac_below"] >= 0.30
    assert low["reach_p99"] > inc["reach_p99"]


def test_targeting_off_counterparts_do_not_collapse(decoded):
    # No direction is required off; what must hold is that the collapse is a targeting-on
    # effect of the geometry: off, the arm keeps its wrist free and neither variant collapses.
    for variant in ("incumbent_off", "low_onset_off"):
        assert decoded[variant]["s_min_J_min"] > 0.01, variant
        assert decoded[variant]["frac_below"] < 0.05, variant
        assert decoded[variant]["coverage"] < 0.5, variant      # the camera is not asked to point
    assert decoded["low_onset_off"]["pe_median"] < decoded["incumbent_off"]["pe_median"]


def test_collapse_needs_the_station_beyond_the_pointing_constrained_reach(demo_campaign):
    """Control experiment: hold the camera station without the backward drift that takes it
    out of reach, and the low onset tracks better *without* collapsing."""
    params = {**demo_campaign.params("low_onset"), "mission.rate": 25.0, "mission.inspect_end": [0.0, 0.1, 0.0]}
    a = simulate_run(params, 0).arrays
    op = a["phase"] == 1
    assert a["s_min_j"][op].min() > SAFETY_FLOOR
    assert np.median(np.linalg.norm(a["ee_position"] - a["ee_position_ref"], axis=1)[op]) < 0.01


def test_decoded_metrics_equal_metrics_of_the_simulated_arrays(decoded, regime_runs):
    _, result, _ = regime_runs["low_onset"]
    a = result.arrays
    direct = window_metrics(a["ee_position"], a["ee_position_ref"], a["s_min_j"], a["reach"],
                            a["target_in_fov"], a["z_b"], a["phase"])
    for key, value in direct.items():
        assert decoded["low_onset"][key] == pytest.approx(value, rel=1e-12, abs=0), key


@pytest.mark.heavy
def test_trade_off_holds_for_every_seed_at_the_default_rate(demo_campaign):
    """The default campaign (50 Hz), three seeds: the directions hold seed by seed."""
    for seed in range(3):
        m = {}
        for variant in ("incumbent", "low_onset"):
            a = simulate_run(demo_campaign.params(variant), seed).arrays
            m[variant] = window_metrics(a["ee_position"], a["ee_position_ref"], a["s_min_j"], a["reach"],
                                        a["target_in_fov"], a["z_b"], a["phase"])
        inc, low = m["incumbent"], m["low_onset"]
        assert low["pe_median"] < inc["pe_median"], seed
        assert low["s_min_J_min"] * 100 <= inc["s_min_J_min"], seed
        assert low["frac_below"] >= 0.30 and low["reach_p99"] > inc["reach_p99"], seed
