"""Any robot's logs, end to end: a fixed-base arm (the pick-and-place example) logged with
standard ROS 2 messages through run, adjudicate, report, place and nightly.

The logs hold JointState with names (the finger joints join at 3 s: ragged arrays; ``effort:
[]``), PoseStamped pose and target whose header stamps are not the log times, a String task
phase and Float64 controller topics. Its template has regime keys (``shelf``) but no witness
check; its claims give one ACCEPT, one REJECT and one proxy INCONCLUSIVE. The metrics are
checked against numpy on mcap-ros2-support's own decode of the same logs.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis.cli import EXIT_OK
from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.resources import SHIPPED
from tests.ros2_std import decoded

TEMPLATE = SHIPPED / "analysis_YAMLs" / "templates" / "pickplace.yaml"
ARM = [f"panda_joint{i}" for i in range(1, 8)]


def _previous(t_src: np.ndarray, values: np.ndarray, t: np.ndarray, tol_ns: float | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """The last sample at or before each clock time, within ``tol_ns`` (default: 5 of the
    topic's own periods, the template's rule; ``np.inf``: held, a state)."""
    order = np.argsort(t_src, kind="stable")
    t_src, values = t_src[order], values[order]
    if tol_ns is None:
        tol_ns = 5 * np.median(np.diff(np.unique(t_src)))
    idx = np.searchsorted(t_src, t, side="right") - 1
    ok = (idx >= 0) & (t - t_src[np.clip(idx, 0, None)] <= tol_ns)
    return values[np.clip(idx, 0, None)], ok


def _stamp(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def _reference(path: Path) -> dict[str, float]:
    """The template's metrics computed here: clock = the controller's ticks (/controller/s_min
    log times), previous alignment within 5 of each topic's periods, the text phase held;
    the manipulability and reach with Pinocchio itself."""
    d = decoded(path)
    clock = np.unique([t for t, _ in d["/controller/s_min"]])
    ph_t = np.array([t for t, _ in d["/task_phase"]])
    phase, ph_ok = _previous(ph_t, np.array([m.data for _, m in d["/task_phase"]], dtype=object), clock, np.inf)
    place = ph_ok & (phase == "place")

    def pose(topic: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        msgs = d[topic]
        t = np.array([_stamp(m) for _, m in msgs])
        pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in msgs])
        quat = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
                         for _, m in msgs])
        return t, pos, quat

    t_ee, ee, q_ee = pose("/ee_pose")
    t_rf, rf, q_rf = pose("/ee_target")
    ee_c, ok1 = _previous(t_ee, ee, clock)
    rf_c, ok2 = _previous(t_rf, rf, clock)
    pe = np.linalg.norm(ee_c - rf_c, axis=1)
    qa, _ = _previous(t_ee, q_ee, clock)
    qb, _ = _previous(t_rf, q_rf, clock)
    qa, qb = qa / np.linalg.norm(qa, axis=1, keepdims=True), qb / np.linalg.norm(qb, axis=1, keepdims=True)
    oe = 2 * np.arccos(np.clip(np.abs(np.sum(qa * qb, axis=1)), 0, 1))  # the textbook form, not ours

    def floats(topic: str) -> tuple[np.ndarray, np.ndarray]:
        t = np.array([t for t, _ in d[topic]])
        return _previous(t, np.array([m.data for _, m in d[topic]]), clock)

    s, s_ok = floats("/controller/s_min")
    margin, m_ok = floats("/controller/joint_limit_margin")
    js_t = np.array([t for t, _ in d["/joint_states"]])
    q_all = np.array([[dict(zip(m.name, m.position, strict=True))[j] for j in ARM] for _, m in d["/joint_states"]])
    q_c, _ = _previous(js_t, q_all, clock)
    q7 = q_c[:, 6]
    manip, reach = _pinocchio(q_c[place & s_ok])
    ok = ok1 & ok2
    return {
        "pe_p99": float(np.percentile(pe[place & ok], 99)),
        "oe_p99": float(np.percentile(oe[ok], 99)),
        "s_min_J_min": float(s[place & s_ok].min()),
        "s_min_J_frac_below": float(np.mean(s[place & s_ok] < 0.02)),
        "margin_min": float(margin[m_ok].min()),
        "q7_max": float(q7.max()),
        "manipulability_min": float(manip.min()),
        "reach_p99": float(np.percentile(reach, 99)),
    }


def _pinocchio(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Manipulability sqrt(det(J J^T)) of the TCP Jacobian and the distance from joint 1's mount
    to the TCP, per sample, from Pinocchio's own calls on the URDF (fingers locked)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(SHIPPED / "analysis_YAMLs" / "robots" / "panda.urdf"))
    lock = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    data = model.createData()
    tcp = model.getFrameId("panda_hand_tcp")
    j1 = model.getJointId("panda_joint1")
    manip, reach = [], []
    for qi in q:
        pin.computeJointJacobians(model, data, qi)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, tcp, pin.LOCAL_WORLD_ALIGNED)
        manip.append(np.sqrt(np.linalg.det(J @ J.T)))
        mount = data.oMi[model.parents[j1]].act(model.jointPlacements[j1]).translation
        reach.append(np.linalg.norm(data.oMf[tcp].translation - mount))
    return np.array(manip), np.array(reach)


@pytest.fixture(scope="module")
def checked_in(pickplace_logs: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ground_arm") / "night"
    assert cli_main(["run", str(TEMPLATE), "--logs", str(pickplace_logs), "--out", str(out), "--no-cache",
                     "--jobs", "2"]) == EXIT_OK
    return out


def test_metrics_equal_numpy_on_mcap_ros2_decoded_logs(checked_in: Path, pickplace_logs: Path) -> None:
    ck = load_checkin(checked_in)
    assert len(ck.runs) == 18 and all(r.status == "ok" for r in ck.runs), [r.reasons for r in ck.runs]
    assert ck.regime_keys == ("shelf",) and {r.regime["shelf"] for r in ck.runs} == {"far", "near"}
    for run in ck.runs[::3]:  # a sample of the runs, every variant's shelf among them
        want = _reference(Path(run.log))
        got = {m.metric: m.value for m in ck.metrics if m.run == run.run}
        for metric, value in want.items():
            tol = 1e-9 if metric in ("oe_p99", "manipulability_min") else 1e-12  # arccos vs atan2; det vs SVD
            assert got[metric] == pytest.approx(value, rel=tol, abs=1e-12), (run.run, metric)


def test_the_witnesses_are_recomputed_from_the_panda_urdf(checked_in: Path) -> None:
    ck = load_checkin(checked_in)
    assert ck.manifest.robot is not None and ck.manifest.robot.path.endswith("panda.urdf")
    for run in ck.runs:
        wc = run.witness_check
        assert wc is not None and wc.partner == "manipulability" and wc.flagged == ()
        assert wc.max_dev["s_min_J"] < 1e-12  # the controller's own s_min equals the recomputation
        # the low onset's dip is physical: s_min_J and the manipulability collapse together
        assert wc.collapse_together is (run.variant == "low_onset"), run.run


def test_ragged_joint_states_are_said_not_marked(checked_in: Path) -> None:
    ck = load_checkin(checked_in)
    for run in ck.runs:
        notes = " ".join(run.reasons)
        assert "'panda_finger_joint1' missing in" in notes and run.status == "ok"
        fingers = [m for m in ck.metrics if m.run == run.run and m.metric == "finger_final"]
        assert fingers[0].value is not None and fingers[0].value > 0  # the gripper's last opening, after 3 s


def test_claims_accept_reject_and_refuse_a_proxy(checked_in: Path, capsys) -> None:
    assert cli_main(["adjudicate", str(checked_in)]) == EXIT_OK
    out = capsys.readouterr().out
    verdicts = {line.split(":")[0]: line.split(":")[1].strip() for line in out.splitlines()}
    assert verdicts == {"low_onset_far_tracking": "REJECT", "low_onset_far_on_near_proxy": "INCONCLUSIVE",
                        "jl_avoid_near_orientation": "ACCEPT"}, out
    assert "gate s_min_J_min >= 0.01 FAILS" in out and "never judged on a proxy" in out
    assert "s_min_J and manipulability recomputed from the logged configuration collapse together" in out


def test_report_place_and_nightly_on_the_users_robot(checked_in: Path, pickplace_logs: Path, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    assert cli_main(["report", str(checked_in), "--no-pdf"]) == EXIT_OK
    tex = next(checked_in.parent.glob("reports/run_*/report.tex")).read_text()
    assert "shelf=near" in tex and "targeting" not in tex
    wiki = tmp_path / "wiki"
    (wiki / "assets").mkdir(parents=True)
    (wiki / "arm.md").write_text(
        "# Our arm\n\n<!-- evidence:begin id=tonight figures=oe metrics=oe_p99,margin_min "
        "variants=incumbent_near,jl_avoid_near claims=jl_avoid_near_orientation experiment=demo_pickplace -->\n"
        "<!-- evidence:end -->\n")
    project = tmp_path / "project"
    project.mkdir()
    monkeypatch.chdir(project)
    shutil.copytree(pickplace_logs, project / "logs" / "demo" / "pickplace")
    code = cli_main(["nightly", "--template", str(TEMPLATE), "--wiki", str(wiki), "--no-pdf", "--jobs", "2",
                     "--date", "2026-12-16"])
    out = capsys.readouterr().out
    assert code == EXIT_OK, out
    assert "ACCEPT       jl_avoid_near_orientation" in out and "wiki-check: OK" in out
    page = (wiki / "arm.md").read_text()
    assert "**ACCEPT**" in page and "| `oe_p99` | rad |" in page and (wiki / "assets" / "demo_pickplace--oe.png").is_file()
    assert list(project.glob("logs/logs_Dec16_26/demo_pickplace/run/checkin_*/manifest.json"))
