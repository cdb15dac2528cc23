"""Numbers that say when they are weak (issue 21), on logs a ROS 2 robot writes.

The logs (standard messages, written with mcap-ros2-support): a 500 Hz ``/ee_pose`` (the
clock), a 10 Hz ``/ee_target`` with a hole, a 1 Hz ``std_msgs/String`` task phase, a 50 Hz
``/joint_states`` with a 2 s hole and a one-shot ``/calibration``. The template gives no
tolerance anywhere: each signal is aligned by its own topic's rate, the phase is held until it
changes, the calibration is a constant. Each test names the finding it guards; every one of
them failed on the code before (a template without ``alignment.tolerance_s`` did not load, and
the rest followed from one tolerance for all).
"""
from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from analysis.checkin.alignment import TOLERANCE_PERIODS, alignment_rule, is_latched, is_state
from analysis.checkin.orchestrator.summary import summary_table
from analysis.cli import EXIT_ERROR, EXIT_OK
from analysis.cli import main as cli_main
from analysis.contract.folder import load_checkin
from analysis.schema.template import TemplateError, load_template
from tests.ros2_std import decoded, stamp, write_log

MS = 1_000_000
CLOCK_HZ, TARGET_HZ, JOINTS_HZ = 500, 10, 50
DURATION_S = 15.0
N_CLOCK = int(DURATION_S * CLOCK_HZ)    # 7,500 clock samples
PHASE_AT_S = [0.5 + k for k in range(15)]   # 1 Hz, logged half a second after each phase change
CALIBRATION = 0.125
JOINT_HOLE_S = (8.0, 10.0)                 # no joint state in between

TOPICS = {"/ee_pose": "geometry_msgs/msg/PoseStamped", "/ee_target": "geometry_msgs/msg/PoseStamped",
          "/task_phase": "std_msgs/msg/String", "/joint_states": "sensor_msgs/msg/JointState",
          "/calibration": "std_msgs/msg/Float64"}

TEMPLATE = """\
version: 1
experiment: weak_numbers
runs: {path: logs, metadata: run, regime_keys: [shelf], incumbent: incumbent}
alignment: {clock: /ee_pose}
signals:
  ee:          {topic: /ee_pose, field: pose.position, unit: m}
  target:      {topic: /ee_target, field: pose.position, unit: m}
  pe_vec:      {diff: [ee, target]}
  pe:          {norm: pe_vec}
  elbow:       {topic: /joint_states, field: position, names: name, select: elbow, unit: rad}
  phase:       {topic: /task_phase, field: data}
  calibration: {topic: /calibration, field: data}
windows:
  place:  {signal: phase, equals: place}
  moving: {signal: phase, in: [approach, place]}
metrics:
  pe_p99:    {reducer: p99, signal: pe, window: place, direction: lower}
  pe_median: {reducer: median, signal: pe, window: place}
  pe_max:    {reducer: max, signal: pe, window: place}
  pe_count:  {reducer: count, signal: pe, window: place}
  elbow_max: {reducer: max, signal: elbow, window: moving, min_coverage: 0.8}
  calib:     {reducer: mean, signal: calibration}
claims:
  - id: fast_tracks_better
    candidate: fast
    regime: {shelf: far}
    improves: [{metric: pe_p99, direction: lower}]
    evidence: {min_samples: 100}
"""


def _phase(t: float) -> str:
    return "approach" if t < 3 else "place" if t < 11 else "retreat"


def _target(t: float) -> list[float]:
    return [0.4 + 0.1 * math.sin(0.5 * t), 0.1 * math.cos(0.3 * t), 0.3]


def _pose(t_ns: int, p: list[float]) -> dict:
    return {"header": {"stamp": stamp(t_ns), "frame_id": "base"},
            "pose": {"position": {"x": p[0], "y": p[1], "z": p[2]}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}


@dataclass(frozen=True)
class Run:
    variant: str
    seed: int
    target_hole_s: tuple[float, float] | None = None   # no target message in [a, b)
    error: float = 0.02


def make_log(path: Path, run: Run, *, target_shift_s: float = 0.0, chunk_size: int = 1 << 20) -> Path:
    """One run's log: see the module docstring."""
    msgs: list[tuple[str, int, dict]] = []
    for k in range(N_CLOCK):
        t_ns = k * (1_000_000_000 // CLOCK_HZ)
        t = t_ns * 1e-9
        ee = [x + run.error * math.sin(7 * t + run.seed) * (1 + 0.5 * math.sin(13 * t)) for x in _target(t)]
        msgs.append(("/ee_pose", t_ns, _pose(t_ns, ee)))
    for k in range(int(DURATION_S * TARGET_HZ)):
        t = k / TARGET_HZ
        if run.target_hole_s and run.target_hole_s[0] <= t < run.target_hole_s[1]:
            continue
        t_ns = round((t + target_shift_s) * 1e9)
        msgs.append(("/ee_target", t_ns, _pose(t_ns, _target(t))))
    for t in PHASE_AT_S:
        msgs.append(("/task_phase", round(t * 1e9), {"data": _phase(t - 0.5)}))
    for k in range(int(DURATION_S * JOINTS_HZ)):
        t = k / JOINTS_HZ
        if JOINT_HOLE_S[0] <= t < JOINT_HOLE_S[1]:
            continue
        t_ns = round(t * 1e9)
        msgs.append(("/joint_states", t_ns, {"header": {"stamp": stamp(t_ns), "frame_id": ""}, "name": ["shoulder", "elbow"],
                                             "position": [0.1 * t, 1.0 + 0.3 * math.sin(t + run.seed)],
                                             "velocity": [], "effort": []}))
    msgs.append(("/calibration", 1_000_000_000, {"data": CALIBRATION}))
    msgs.sort(key=lambda m: m[1])
    meta = {"run": {"variant": run.variant, "seed": str(run.seed), "run_id": f"{run.variant}-s{run.seed}", "shelf": "far"}}
    return write_log(path, TOPICS, msgs, meta, chunk_size=chunk_size, metadata_first=True)


RUNS = {
    "incumbent-s0": Run("incumbent", 0, target_hole_s=(6.1, 6.6)),   # a 0.6 s hole: 0.988 of the place window
    "fast-s0": Run("fast", 0, error=0.01),
    "fast-s1": Run("fast", 1, target_hole_s=(5.1, 7.6), error=0.01),  # a 2.6 s hole: low coverage
}


@pytest.fixture(scope="module")
def project(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A project folder: the template, the three runs' logs, a wiki."""
    root = tmp_path_factory.mktemp("weak")
    (root / "logs").mkdir()
    for name, run in RUNS.items():
        make_log(root / "logs" / f"{name}.mcap", run)
    (root / "checkin.yaml").write_text(TEMPLATE)
    (root / "wiki" / "assets").mkdir(parents=True)
    (root / "wiki" / "arm.md").write_text(
        "# Our arm\n\n<!-- evidence:begin id=tonight metrics=pe_p99,pe_median experiment=weak_numbers -->\n"
        "<!-- evidence:end -->\n")
    return root


@pytest.fixture(scope="module")
def checked_in(project: Path) -> Path:
    out = project / "night"
    assert cli_main(["run", str(project / "checkin.yaml"), "--logs", str(project / "logs"), "--out", str(out),
                     "--no-cache", "--jobs", "1"]) == EXIT_OK
    return out


# --- the independent computation: numpy on mcap-ros2-support's decode ----------------------

def _held(t_src: np.ndarray, values: np.ndarray, clock: np.ndarray, tol: float | None) -> tuple[np.ndarray, np.ndarray]:
    """The last source sample at or before each clock time, and where there is one within ``tol`` ns."""
    idx = np.searchsorted(t_src, clock, side="right") - 1
    ok = idx >= 0
    if tol is not None:
        ok &= clock - t_src[np.clip(idx, 0, None)] <= tol
    return values[np.clip(idx, 0, None)], ok


def _time_weighted_median(d: np.ndarray) -> float:
    """The interval the typical instant of a stream lies in (numpy here, not the tool's)."""
    d = np.sort(d.astype(float))
    return float(d[np.searchsorted(np.cumsum(d), d.sum() / 2)])


def reference(path: Path) -> dict[str, tuple[float, float]]:
    """metric -> (value, coverage), computed here from the decoded messages: each sampled topic
    within 5 of its own periods (a gap, as checkin info says), the phase held, the calibration a
    constant. (The logs are uniform: their typical period is the median interval.)"""
    d = decoded(path)
    clock = np.unique([t for t, _ in d["/ee_pose"]])
    ee = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in d["/ee_pose"]])
    t_tg = np.array([t for t, _ in d["/ee_target"]])
    tg = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in d["/ee_target"]])
    tg_c, tg_ok = _held(t_tg, tg, clock, 5 * np.median(np.diff(t_tg)))
    phase, ph_ok = _held(np.array([t for t, _ in d["/task_phase"]]), np.array([m.data for _, m in d["/task_phase"]],
                                                                                dtype=object), clock, None)
    place = ph_ok & (phase == "place")
    moving = ph_ok & np.isin(phase, ["approach", "place"])
    pe = np.linalg.norm(ee - tg_c, axis=1)
    fin = place & tg_ok
    t_js = np.array([t for t, _ in d["/joint_states"]])
    elbow = np.array([dict(zip(m.name, m.position, strict=True))["elbow"] for _, m in d["/joint_states"]])
    el, el_ok = _held(t_js, elbow, clock, 5 * np.median(np.diff(t_js)))
    (calib,) = [m.data for _, m in d["/calibration"]]
    cov = float(fin.sum() / place.sum())
    return {"pe_p99": (float(np.percentile(pe[fin], 99)), cov), "pe_median": (float(np.median(pe[fin])), cov),
            "pe_max": (float(pe[fin].max()), cov), "pe_count": (float(fin.sum()), cov),
            "elbow_max": (float(el[moving & el_ok].max()), float((moving & el_ok).sum() / moving.sum())),
            "calib": (float(calib), 1.0)}


# --- finding 1: a 1 Hz String phase, a 10 Hz target, a 500 Hz clock ----------------------------

def test_metrics_and_coverage_equal_numpy_on_the_mcap_ros2_decode(checked_in: Path, project: Path) -> None:
    ck = load_checkin(checked_in)
    assert {r.run: r.status for r in ck.runs} == dict.fromkeys(RUNS, "ok"), [r.reasons for r in ck.runs]
    for run in ck.runs:
        want = reference(project / "logs" / f"{run.run}.mcap")
        got = {m.metric: m for m in ck.metrics if m.run == run.run}
        for metric, (value, coverage) in want.items():
            assert got[metric].value == pytest.approx(value, rel=1e-12, abs=1e-15), (run.run, metric)
            assert got[metric].coverage == pytest.approx(coverage, rel=1e-12), (run.run, metric)
    place = [m for m in ck.metrics if m.run == "fast-s0" and m.metric == "pe_count"][0]
    assert place.value == 4000 and place.coverage == 1.0  # the held phase: 3.5 .. 11.5 s of the 7,500 samples


def test_a_template_wide_tolerance_never_cuts_a_state_short(project: Path, tmp_path: Path) -> None:
    """The finding as written: one small tolerance for every signal (the target given its own),
    the 1 Hz phase without one. It is held until it changes: the place window is all of its
    4,000 clock samples, not the few within 4 ms of each phase message."""
    text = TEMPLATE.replace("alignment: {clock: /ee_pose}", "alignment: {clock: /ee_pose, tolerance_s: 0.004}").replace(
        "target:      {topic: /ee_target, field: pose.position, unit: m}",
        "target:      {topic: /ee_target, field: pose.position, unit: m, tolerance_s: 0.3}")
    (tmp_path / "t.yaml").write_text(text)
    logs = tmp_path / "logs"
    logs.mkdir()
    for name in ("fast-s0", "incumbent-s0"):
        shutil.copy(project / "logs" / f"{name}.mcap", logs)
    assert cli_main(["run", str(tmp_path / "t.yaml"), "--logs", str(logs), "--out", str(tmp_path / "night"),
                     "--no-cache", "--jobs", "1"]) == EXIT_OK
    ck = load_checkin(tmp_path / "night")
    got = {m.metric: m for m in ck.metrics if m.run == "fast-s0"}
    want = reference(logs / "fast-s0.mcap")
    assert got["pe_count"].value == 4000 and ck.run("fast-s0").status == "ok"
    assert got["pe_p99"].value == pytest.approx(want["pe_p99"][0], rel=1e-12)


def test_holes_in_an_intact_log_are_coverage_not_damage(checked_in: Path) -> None:
    ck = load_checkin(checked_in)
    inc = ck.run("incumbent-s0")
    assert inc is not None and inc.status == "ok" and inc.damage == ()
    assert any("signal target:" in r and "no source sample within tolerance" in r for r in inc.reasons), inc.reasons
    rec = {m.metric: m for m in ck.metrics if m.run == "incumbent-s0"}
    assert 0.98 < rec["pe_p99"].coverage < 0.99 and not rec["pe_p99"].low_coverage
    low = {m.metric: m for m in ck.metrics if m.run == "fast-s1"}
    assert low["pe_p99"].coverage < 0.8 and low["pe_p99"].low_coverage and low["pe_p99"].min_coverage == 0.95
    # the joints' 2 s hole is not bridged (their own 5 x 20 ms), and the metric's own threshold applies
    assert 0.8 < rec["elbow_max"].coverage < 0.95 and rec["elbow_max"].min_coverage == 0.8
    assert not rec["elbow_max"].low_coverage


def test_each_signal_is_aligned_by_its_own_rule(project: Path) -> None:
    from analysis.checkin.signals import evaluate_signals
    from analysis.ingest import open_log

    log = open_log(project / "logs" / "incumbent-s0.mcap")
    sig = evaluate_signals(load_template(project / "checkin.yaml"), log.arrays, read=log.read)
    rules = sig.rules
    assert rules["target"].kind == "sampled" and rules["target"].tolerance_ns == 500 * MS == TOLERANCE_PERIODS * 100 * MS
    assert rules["elbow"].tolerance_ns == TOLERANCE_PERIODS * 20 * MS and rules["ee"].tolerance_ns == TOLERANCE_PERIODS * 2 * MS
    assert rules["phase"].kind == "state" and rules["phase"].tolerance_ns is None
    assert rules["calibration"].kind == "constant"
    # the one-shot calibration (logged at 1 s) holds from the clock's first sample; the phase
    # has no value before its first message (0.5 s)
    assert np.all(sig.values["calibration"] == CALIBRATION)
    assert sig.values["phase"][0] is None and sig.values["phase"][250] == "approach"


# --- finding 2: a topic wholly outside the clock's time span --------------------------------

def test_a_topic_outside_the_clock_span_is_not_damage(project: Path, tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    make_log(logs / "late.mcap", Run("incumbent", 0), target_shift_s=20.0)  # every target after the clock ends
    out = tmp_path / "night"
    assert cli_main(["run", str(project / "checkin.yaml"), "--logs", str(logs), "--out", str(out), "--no-cache",
                     "--jobs", "1"]) == EXIT_OK
    ck = load_checkin(out)
    (run,) = ck.runs
    assert run.status == "ok" and run.damage == (), run.reasons
    pe = next(m for m in ck.metrics if m.metric == "pe_p99")
    assert pe.value is None and pe.coverage == 0.0 and pe.low_coverage
    h = ck.headline("incumbent", "pe_p99")
    assert h.value is None and h.mark == "0/1" and h.excluded[0].why == "no value"


# --- finding 3: one tolerance for all --------------------------------------------------------

def test_the_alignment_rule() -> None:
    t = np.arange(0, 10_000, 16) * MS                       # 62.5 Hz
    rule = alignment_rule(t)
    assert rule.kind == "sampled" and rule.tolerance_ns == 5 * 16 * MS and rule.period_ns == 16 * MS
    # two broadcasters 0.4 ms apart every 16 ms: the period is 16 ms (time-weighted), not 0.4 ms
    pairs = np.sort(np.concatenate([t, t + 400_000]))
    assert alignment_rule(pairs).period_ns == 15_600_000
    one = alignment_rule(np.array([22_700 * MS]))             # a one-shot topic is a constant, not a 22.7 s tolerance
    assert one.kind == "constant" and one.tolerance_ns is None
    assert alignment_rule(t, state=True).kind == "state"
    assert alignment_rule(t, latched=True).kind == "state"
    assert alignment_rule(t, state=True, hold=False).tolerance_ns == 5 * 16 * MS
    assert alignment_rule(t, hold=True).kind == "state"
    assert alignment_rule(t, state=True, tolerance_s=0.5).tolerance_ns == 500 * MS
    assert alignment_rule(t, default_tolerance_s=0.2).tolerance_ns == 200 * MS
    assert alignment_rule(t, state=True, default_tolerance_s=0.2).kind == "state"  # the template-wide one samples
    assert is_state(np.array(["a"], dtype=object)) and is_state(np.array([1], np.uint8))
    assert is_state(np.array([True])) and not is_state(np.array([1], np.int64)) and not is_state(np.array([1.0]))
    assert is_latched({"offered_qos_profiles": "- history: keep_last\n  depth: 1\n  durability: transient_local\n"})
    assert is_latched({"offered_qos_profiles": "- history: 1\n  depth: 1\n  durability: 1\n"})
    assert is_latched({"latching": "1"}) and not is_latched({"offered_qos_profiles": "[]"})


@pytest.fixture(scope="module")
def turtlebot(real_recordings: Path) -> Path:
    path = real_recordings / "evo" / "nav2_turtlebot.mcap"
    if not path.is_file():
        pytest.skip(f"{path} not found: place it with python scripts/real_recordings.py place --mirror DIR")
    return path


def test_a_real_recording_latched_and_one_shot_topics(turtlebot: Path, tmp_path: Path) -> None:
    """nav2's turtlebot: /tf at 55.7 Hz the clock, /odom at 27 Hz with holes up to 2.2 s, a
    latched /amcl_pose at 1.4 Hz and a one-message /tf_static."""
    from analysis.checkin.signals import evaluate_signals
    from analysis.ingest import open_log

    (tmp_path / "t.yaml").write_text("""\
version: 1
experiment: turtlebot
runs: {path: ., incumbent: nav2_turtlebot}
alignment: {clock: /tf}
signals:
  odom_x:   {topic: /odom, field: pose.pose.position.x, unit: m}
  amcl_x:   {topic: /amcl_pose, field: pose.pose.position.x, unit: m}
  static:   {topic: /tf_static, field: transforms.transform.translation.x, unit: m}
  static_0: {column: [static, 0]}
metrics:
  odom_x_max: {reducer: max, signal: odom_x}
  amcl_final: {reducer: final, signal: amcl_x}
  static_0:   {reducer: mean, signal: static_0}
""")
    template = load_template(tmp_path / "t.yaml")
    log = open_log(turtlebot)
    latched = {c.topic for c in log.channels if is_latched(c.metadata)}
    assert latched == {"/tf_static", "/amcl_pose"}
    sig = evaluate_signals(template, log.arrays, read=log.read, latched=latched)
    assert sig.rules["static"].kind == "constant" and sig.rules["amcl_x"].kind == "state"
    clock = np.unique(log.arrays("/tf")["log_time_ns"])
    odom = log.arrays("/odom", ["pose.pose.position.x"])
    t_o = odom["log_time_ns"]
    _, ok = _held(t_o, odom["pose.pose.position.x"], clock, 5 * _time_weighted_median(np.diff(t_o)))
    assert sig.n_unaligned["odom_x"] == int((~ok).sum()) > 0  # its holes are not bridged
    amcl = log.arrays("/amcl_pose", ["pose.pose.position.x"])
    held, has = _held(amcl["log_time_ns"], amcl["pose.pose.position.x"], clock, None)
    np.testing.assert_array_equal(sig.values["amcl_x"][has], held[has])
    assert np.isnan(sig.values["amcl_x"][~has]).all() and (~has).sum() < 50  # before its first message
    static = log.arrays("/tf_static")["transforms.transform.translation.x"][0, 0]
    assert np.all(sig.values["static_0"] == static)


# --- finding 4: a damaged run averaged into the headline unmarked ----------------------------

@pytest.fixture(scope="module")
def weak_night(project: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A dated check-in (its history appended) of the three runs and a fourth of ``fast`` cut
    to 70 %: damaged."""
    root = tmp_path_factory.mktemp("weak_night")
    logs = root / "logs" / "tonight"
    logs.mkdir(parents=True)
    for name in RUNS:
        shutil.copy(project / "logs" / f"{name}.mcap", logs)
    whole = make_log(root / "whole.mcap", Run("fast", 2, error=0.01), chunk_size=64 << 10)
    data = whole.read_bytes()
    (logs / "fast-s2.mcap").write_bytes(data[: len(data) * 7 // 10])
    shutil.copy(project / "checkin.yaml", root / "checkin.yaml")
    shutil.copytree(project / "wiki", root / "wiki")
    code = cli_main(["nightly", str(root / "checkin.yaml"), "--logs", str(logs), "--project", str(root), "--wiki",
                     str(root / "wiki"), "--no-pdf", "--jobs", "1", "--date", "2026-12-20"])
    assert code == EXIT_OK
    (folder,) = root.glob("logs/logs_Dec20_26/weak_numbers/run/checkin_*")
    return folder


def test_the_headline_leaves_damaged_and_low_coverage_runs_out_and_says_so(weak_night: Path) -> None:
    ck = load_checkin(weak_night)
    assert ck.run("fast-s2").status == "damaged"
    values = {m.run: m.value for m in ck.metrics if m.metric == "pe_p99" and m.variant == "fast"}
    h = ck.headline("fast", "pe_p99")
    assert h.value == values["fast-s0"] and h.runs == ("fast-s0",) and h.mark == "1/3"
    assert {(e.run, e.why) for e in h.excluded} == {("fast-s1", "low coverage"), ("fast-s2", "damaged")}
    assert ck.headline("incumbent", "pe_p99").mark == ""
    # the terminal
    table = summary_table(ck.runs, ck.metrics, ["pe_p99", "pe_median"], "incumbent")
    assert f"{values['fast-s0']:.4g} (1/3)" in table and "k/n: the value rests on k" in table
    assert "run fast-s1 (fast): low coverage: pe_p99, pe_median (coverage 0.7" in table
    assert "run fast-s2 (fast): damaged: pe_p99, pe_median" in table
    # the wiki, and its check
    page = (weak_night.parents[4] / "wiki" / "arm.md").read_text()
    assert f"| {values['fast-s0']:.4g} (1/3 runs) |" in page and "- run fast-s2 (fast): damaged" in page
    # the history's level of the night: the same value and the same mark
    from analysis.history import series
    from analysis.history.store import open_store
    from analysis.history.trends import format_tables, report

    with open_store(weak_night.parents[4] / "logs") as (store, _):
        hist = series.load(store, "weak_numbers", metrics=["pe_p99"])
        assert hist.levels["fast", "pe_p99"][0] == pytest.approx(h.value, rel=1e-15)
        assert (hist.counts["fast", "pe_p99"][0], hist.runs["fast", "pe_p99"][0]) == (1, 3)
        assert "(1/3)" in format_tables(report(store, "weak_numbers", metrics=["pe_p99"]))


def test_the_wiki_check_finds_a_mark_taken_away(weak_night: Path) -> None:
    page = weak_night.parents[4] / "wiki" / "arm.md"
    text = page.read_text()
    try:
        page.write_text(text.replace(" (1/3 runs) |", " (1 run) |"))
        assert cli_main(["wiki-check", "--wiki", str(page.parent)]) == 1
    finally:
        page.write_text(text)
    assert cli_main(["wiki-check", "--wiki", str(page.parent)]) == EXIT_OK


def test_page_one_shows_the_marks_and_what_was_left_out(weak_night: Path) -> None:
    tex = next(weak_night.parent.glob("reports/run_*/report.tex")).read_text()
    assert "\\,{\\scriptsize(1/3)}" in tex and "Left out of these values" in tex
    assert "damaged" in tex and "low coverage" in tex


def test_a_claim_on_a_low_coverage_value_is_inconclusive_saying_so(weak_night: Path) -> None:
    ck = load_checkin(weak_night)
    (v,) = ck.verdicts or ()
    assert v.verdict == "INCONCLUSIVE"
    assert any("pe_p99 of run fast-s1: low coverage" in r for r in v.reasons), v.reasons
    assert any("run fast-s2 is damaged" in r for r in v.reasons), v.reasons


# --- finding 5: typos that exit 0 ------------------------------------------------------------

@pytest.mark.parametrize(("old", "new", "key", "said"), [
    ("select: elbow", "select: elbw", "signals.elbow.select",
     "'elbw' is in none of the 'name' arrays of /joint_states in the 3 log(s) read (did you mean 'elbow'?); "
     "names: elbow, shoulder"),
    ("equals: place", "equals: placing", "windows.place.equals",
     "'placing' is not a value of 'data' on /task_phase in any of the 3 log(s) read (did you mean 'place'?); "
     "values: approach, place, retreat"),
    ("in: [approach, place]", "in: [approach, plaec]", "windows.moving.in[1]", "'plaec' is not a value"),
    ("candidate: fast", "candidate: fsat", "claims[0].candidate", "variant 'fsat' is the variant of none of the 3 run(s)"),
    ("regime: {shelf: far}", "regime: {shelf: farr}", "claims[0].regime.shelf", "no run of the 3 run(s) of the logs has "
     "shelf 'farr' (did you mean 'far'?); shelf values: far"),
])
def test_a_name_that_matches_nothing_is_an_error_before_any_work(project: Path, tmp_path: Path, capsys, old: str,
                                                                   new: str, key: str, said: str) -> None:
    text = TEMPLATE.replace(old, new)
    assert text != TEMPLATE
    (tmp_path / "checkin.yaml").write_text(text)
    shutil.copytree(project / "wiki", tmp_path / "wiki")
    line = next(i for i, x in enumerate(text.splitlines(), start=1) if new in x)
    code = cli_main(["nightly", str(tmp_path / "checkin.yaml"), "--logs", str(project / "logs"), "--project",
                     str(tmp_path), "--wiki", str(tmp_path / "wiki"), "--no-pdf", "--jobs", "1"])
    err = capsys.readouterr().err
    assert code == EXIT_ERROR
    assert f"checkin.yaml:{line}: {key}: " in err and said in err, err
    assert len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("logs/logs_*")) and not list(tmp_path.rglob("CLAIMS.md"))  # nothing written


def test_a_window_value_of_the_wrong_kind_is_said_at_its_line(project: Path, tmp_path: Path) -> None:
    (tmp_path / "checkin.yaml").write_text(TEMPLATE.replace("equals: place", "equals: 2"))
    from analysis.checkin.orchestrator.preflight import preflight

    with pytest.raises(TemplateError, match=r"checkin\.yaml:\d+: windows\.place\.equals: window 'place' .*holds text, "
                                            r"the window asks for the number 2"):
        preflight(load_template(tmp_path / "checkin.yaml"), sorted((project / "logs").glob("*.mcap")))


# --- finding 6: iterating on claims ----------------------------------------------------------

def test_adjudicate_decides_the_given_template_and_supersedes_without_deleting(checked_in: Path, project: Path,
                                                                               tmp_path: Path, capsys) -> None:
    night = tmp_path / "night"
    shutil.copytree(checked_in, night)
    ledger = tmp_path / "CLAIMS.md"
    assert cli_main(["adjudicate", str(night)]) == EXIT_OK
    err = capsys.readouterr().err
    assert err.startswith("checkin adjudicate: claims: the check-in's copy of its template") and "--template FILE" in err
    first = ledger.read_text()
    # an edited claim: decided from the template given, after a dry run that records nothing
    edited = tmp_path / "edited.yaml"
    edited.write_text(TEMPLATE.replace("evidence: {min_samples: 100}", "evidence: {min_samples: 100000}"))
    journal = (tmp_path / "claims.jsonl").read_text()
    verdicts = (night / "verdicts.json").read_bytes()
    assert cli_main(["adjudicate", str(night), "--template", str(edited), "--dry-run"]) == EXIT_OK
    said = capsys.readouterr()
    assert f"claims: of {edited}" in said.err and "dry run: nothing recorded" in said.out
    assert (ledger.read_text(), (tmp_path / "claims.jsonl").read_text()) == (first, journal)
    assert (night / "verdicts.json").read_bytes() == verdicts
    assert cli_main(["adjudicate", str(night), "--template", str(edited)]) == EXIT_OK
    capsys.readouterr()
    text = ledger.read_text()
    assert text.startswith(first)  # earlier entries kept byte for byte
    records = [json.loads(x) for x in (tmp_path / "claims.jsonl").read_text().splitlines()]
    assert len(records) == 2 and records[0]["supersedes"] is None
    assert records[1]["supersedes"]["adjudication_id"] == records[0]["adjudication_id"]
    assert records[1]["template_sha256"] != records[0]["template_sha256"] and records[1]["claims_from"] == str(edited)
    assert "min_samples 100000" in json.dumps(records[1]["reasons"]) or "100000" in text
    new = text[len(first):]
    assert "(supersedes " in new and f"adjudication `{records[0]['adjudication_id']}`" in new
    assert f"template sha256 `{records[1]['template_sha256']}`" in new


def test_adjudicate_refuses_a_claim_naming_no_run_and_appends_nothing(checked_in: Path, tmp_path: Path, capsys) -> None:
    night = tmp_path / "night"
    shutil.copytree(checked_in, night)
    typo = tmp_path / "typo.yaml"
    typo.write_text(TEMPLATE.replace("candidate: fast", "candidate: hi_gain"))
    assert cli_main(["adjudicate", str(night), "--template", str(typo)]) == EXIT_ERROR
    assert "claims[0].candidate: claim 'fast_tracks_better': variant 'hi_gain' is the variant of none of the 3 run(s)" \
        in capsys.readouterr().err
    assert not (tmp_path / "CLAIMS.md").exists() and not (night / "verdicts.json").exists()


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize(("old", "new", "said"), [
    ("alignment: {clock: /ee_pose}", "alignment: {clock: /ee_pose, min_coverage: 1.5}",
     "alignment.min_coverage: must be a fraction in (0, 1] (of a window's clock samples), got 1.5"),
    ("window: moving, min_coverage: 0.8}", "window: moving, min_coverage: 0}",
     "metrics.elbow_max.min_coverage: must be a fraction in (0, 1]"),
    ("target:      {topic: /ee_target, field: pose.position, unit: m}",
     "target:      {topic: /ee_target, field: pose.position, unit: m, tolerance_s: -0.1}",
     "signals.target.tolerance_s: must be a finite number >= 0, got -0.1"),
    ("phase:       {topic: /task_phase, field: data}", "phase:       {topic: /task_phase, field: data, hold: yes please}",
     "signals.phase.hold: expected true/false"),
])
def test_bad_thresholds_are_one_line_at_their_key(tmp_path: Path, old: str, new: str, said: str) -> None:
    text = TEMPLATE.replace(old, new)
    assert text != TEMPLATE
    (tmp_path / "t.yaml").write_text(text)
    line = next(i for i, x in enumerate(text.splitlines(), start=1) if new in x)
    with pytest.raises(TemplateError) as err:
        load_template(tmp_path / "t.yaml")
    assert str(err.value).startswith(f"{tmp_path / 't.yaml'}:{line}: {said}"), str(err.value)
