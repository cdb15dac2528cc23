"""The pick-and-place logs, read back with mcap-ros2-support's decoder and checked against
physics computed here (Pinocchio on the URDF, numpy): the messages are standard ROS 2 ones as
described, the logged pose is the forward kinematics of the logged joints, the controller's
logged s_min is the logged configuration's, and the two designed claims are in the data."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from analysis.demo.pickplace.msgs import DEFINITIONS, schema_text
from analysis.robot import RobotModel, assemble_configuration, batch_witnesses, joint_table
from pickplace.common import PANDA
from pickplace.logread import Decoded, decode
from pickplace.physics import ARM, Measured, arm_model, measure

FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


@pytest.fixture(scope="module")
def decoded(campaign_logs: dict[str, Path]) -> dict[str, Decoded]:
    return {name: decode(path) for name, path in campaign_logs.items()}


@pytest.fixture(scope="module")
def measured(decoded: dict[str, Decoded]) -> dict[str, Measured]:
    return {name: measure(d, str(PANDA)) for name, d in decoded.items()}


def test_campaign_files_and_metadata(campaign_logs: dict[str, Path], decoded: dict[str, Decoded]) -> None:
    variants = ["incumbent", "low_onset", "jl_avoid", "incumbent_near", "low_onset_near", "jl_avoid_near"]
    assert sorted(campaign_logs) == sorted(f"{v}_s{s}" for v in variants for s in (0, 1, 2))
    assert not [p for p in next(iter(campaign_logs.values())).parent.parent.iterdir() if "staging" in p.name]
    for name, d in decoded.items():
        meta = d.metadata["pickplace_run"]
        variant, seed = name.rsplit("_s", 1)
        assert meta["variant"] == variant and meta["seed"] == seed and meta["campaign"] == "pickplace"
        assert meta["shelf"] == ("near" if variant.endswith("_near") else "far")
        assert json.loads(meta["regime_keys"]) == ["shelf"] and json.loads(meta["joints"]) == list(ARM)
        params = json.loads(meta["params"])
        assert params["task.shelf"] == meta["shelf"]
        assert yaml.safe_load(d.attachments["config.yaml"])["task"]["shelf"] == meta["shelf"]
        assert params["controller.dls.onset"] == (0.005 if variant.startswith("low_onset") else 0.06)


def test_every_message_is_a_standard_ros2_message(decoded: dict[str, Decoded]) -> None:
    d = decoded["incumbent_s0"]
    types = {"/joint_states": "sensor_msgs/msg/JointState", "/ee_pose": "geometry_msgs/msg/PoseStamped",
             "/ee_target": "geometry_msgs/msg/PoseStamped", "/task_phase": "std_msgs/msg/String",
             "/controller/effort_norm": "std_msgs/msg/Float64", "/controller/s_min": "std_msgs/msg/Float64",
             "/controller/damping": "std_msgs/msg/Float64", "/controller/joint_limit_margin": "std_msgs/msg/Float64"}
    assert {t: s for t, (s, _) in d.schemas.items()} == types
    for name, text in d.schemas.values():
        short = name.replace("/msg/", "/")
        assert text == schema_text(short)
        assert text.startswith(DEFINITIONS[short])
    # the texts are ROS 2's: std_msgs/String byte for byte as rosbag2's own test bags store it
    assert DEFINITIONS["std_msgs/String"].endswith("\n\nstring data\n")
    duration = 9.5
    rates = {"/joint_states": 500, "/ee_pose": 100, "/ee_target": 100, "/controller/s_min": 100}
    for topic, hz in rates.items():
        assert len(d.messages[topic]) == round(duration * hz)
    for name, dec in decoded.items():  # every message of every log decoded (the fixture read them all)
        assert sum(len(v) for v in dec.messages.values()) > 9000, name


def test_joint_states_are_ragged_with_empty_effort_and_late_stamps(decoded: dict[str, Decoded]) -> None:
    d = decoded["jl_avoid_near_s1"]
    states = [m for _, m in d.messages["/joint_states"]]
    stamps = d.stamps("/joint_states")
    t = (stamps - stamps[0]) / 1e9
    with_fingers = np.array([len(m.name) == 9 for m in states])
    # the gripper's joints appear at 3.0 s (plant.gripper.appears_s) and stay
    assert not with_fingers[t < 3.0].any() and with_fingers[t >= 3.0].all()
    for m in states:
        assert list(m.name[:7]) == list(ARM) and tuple(m.name[7:]) in ((), FINGERS)
        assert len(m.position) == len(m.velocity) == len(m.name)
        assert list(m.effort) == []
    # a realistic sensor delay: logged 0.4 ms (+ jitter) after the measurement
    late = d.log_times("/joint_states") - stamps
    assert late.min() >= 400_000 and np.median(late) < 1_000_000
    assert np.all(np.diff(stamps) == 2_000_000)  # 500 Hz
    pose_late = d.log_times("/ee_pose") - d.stamps("/ee_pose")
    assert pose_late.min() >= 1_200_000
    # ragged -> columns by name: the finger is NaN before it appears, the arm never
    table = joint_table([list(m.name) for m in states], [list(m.position) for m in states])
    assert np.isnan(table["panda_finger_joint1"][t < 3.0]).all() and not np.isnan(table["panda_joint4"]).any()
    # the fingers close on the 5 cm object (2.5 cm each) during the grasp and open at release
    finger = table["panda_finger_joint1"]
    assert np.nanmax(finger) == pytest.approx(0.04, abs=1e-4) and np.nanmin(finger) == pytest.approx(0.025, abs=1e-4)


def test_phases_are_strings_in_order(decoded: dict[str, Decoded]) -> None:
    phases = [m.data for _, m in decoded["incumbent_s0"].messages["/task_phase"]]
    changes = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    assert changes == ["approach", "grasp", "place"]
    assert 9 <= sum(p == "grasp" for p in phases) <= 16  # 1.4 s at 10 Hz, plus the change message


def test_logged_pose_is_the_forward_kinematics_of_the_logged_joints(decoded: dict[str, Decoded]) -> None:
    model, _ = arm_model(str(PANDA))
    data = model.createData()
    fid = model.getFrameId("panda_hand_tcp")
    for name in ("incumbent_s0", "low_onset_s1", "jl_avoid_near_s0"):
        d = decoded[name]
        states = {s: m for s, (_, m) in zip(d.stamps("/joint_states"), d.messages["/joint_states"], strict=True)}
        pos, quat = d.poses("/ee_pose")
        for i, stamp in enumerate(d.stamps("/ee_pose")):
            m = states[stamp]  # the joint state measured at the pose's header stamp
            q = np.array([m.position[list(m.name).index(j)] for j in ARM])
            pin.framesForwardKinematics(model, data, q)
            np.testing.assert_allclose(pos[i], data.oMf[fid].translation, atol=1e-12)
            R = pin.Quaternion(quat[i, 3], *quat[i, :3]).toRotationMatrix()
            np.testing.assert_allclose(R, data.oMf[fid].rotation, atol=1e-12)


def test_logged_s_min_is_the_logged_configurations(measured: dict[str, Measured], decoded: dict[str, Decoded]) -> None:
    for name, m in measured.items():
        np.testing.assert_allclose(m.s_min_logged, m.s_min_recomputed, rtol=0, atol=1e-12, err_msg=name)
    # and through the tool's own path: joints by name from the ragged states -> batch witnesses
    robot = RobotModel(PANDA, "fixed", "panda_hand_tcp", joints=ARM)
    d = decoded["low_onset_s0"]
    states = [m for _, m in d.messages["/joint_states"]]
    table = joint_table([list(s.name) for s in states], [list(s.position) for s in states])
    w = batch_witnesses(robot, assemble_configuration(robot, table, source="/joint_states"))
    np.testing.assert_allclose(w["s_min_J"][::5], measured["low_onset_s0"].s_min_recomputed, atol=1e-12)
    pos, _ = d.poses("/ee_pose")
    np.testing.assert_allclose(w["ee_position"][::5], pos, atol=1e-12)


def test_joint_rates_stay_within_the_published_limits(decoded: dict[str, Decoded]) -> None:
    limits = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
    for name, d in decoded.items():
        v = np.array([m.velocity[:7] for _, m in d.messages["/joint_states"]])
        assert np.all(np.abs(v) <= limits + 0.006), name  # measured: the rate plus 1e-3 rad/s noise


def _place(m: Measured, values: np.ndarray, phase: np.ndarray) -> np.ndarray:
    return values[phase == "place"]


def test_reject_story_low_onset_tracks_better_only_through_the_reach_singularity(measured: dict[str, Measured]) -> None:
    # far shelf: the place sits 2 mm past the edge of the arm's reach (gripper down)
    for seed in (0, 1):
        inc, low = measured[f"incumbent_s{seed}"], measured[f"low_onset_s{seed}"]
        pe_inc = np.percentile(_place(inc, inc.pe, inc.pose_phase), 99)
        pe_low = np.percentile(_place(low, low.pe, low.pose_phase), 99)
        assert pe_low < 0.6 * pe_inc  # the claimed improvement is real
        s_inc = _place(inc, inc.s_min_recomputed, inc.controller_phase)
        s_low = _place(low, low.s_min_recomputed, low.controller_phase)
        assert s_inc.min() > 0.025 and np.mean(s_inc < 0.02) == 0.0
        assert s_low.min() < 0.004 and np.mean(s_low < 0.02) > 0.2  # the elbow at its stretch
        assert low.manipulability.min() < 0.1 * inc.manipulability.min()


def test_accept_story_joint_limit_avoidance_keeps_the_wrist_off_its_limit(measured: dict[str, Measured]) -> None:
    # near shelf, the object turned to -1.5 rad: without the nullspace term joint 7 runs into
    # its 2.8973 rad limit and the object is set down rotated
    for seed in (0, 1):
        inc, jl = measured[f"incumbent_near_s{seed}"], measured[f"jl_avoid_near_s{seed}"]
        assert inc.margin.min() < 1e-3 and jl.margin.min() > 0.02
        assert np.argmin(np.abs(inc.q[np.argmin(inc.margin)] - 2.8973)) == 6  # it is joint 7
        oe_inc, oe_jl = np.percentile(inc.oe, 99), np.percentile(jl.oe, 99)
        assert oe_inc > np.radians(3.0) and oe_jl < np.radians(1.5)
        assert np.percentile(jl.pe, 99) < 0.008  # position tracking unharmed (mm)
        assert jl.s_min_recomputed.min() > 0.05  # conditioning holds
