"""Alignment against hand-computed values, derived signals against numpy, windows, errors."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.checkin.signals import SignalError, Signals, align, evaluate_signals, window_mask
from analysis.schema.template import TemplateError, WindowSpec, load_template

MS = 1_000_000  # ns

# source samples at 0, 10, 20, 30 ms; clock probes around them
T_SRC = np.array([0, 10, 20, 30]) * MS
V_SRC = np.array([0.0, 1.0, 2.0, 3.0])
T_CLOCK = np.array([-5, 0, 5, 10, 14, 16, 25, 40]) * MS


@pytest.mark.parametrize(("method", "expected"), [
    # -5: nothing before (previous) / 5 ms to sample 0; 40: 10 ms past the last sample
    ("previous", [np.nan, 0, 0, 1, 1, 1, 2, np.nan]),
    ("nearest", [0, 0, 0, 1, 1, 2, 2, np.nan]),  # 5 and 25 are ties: the earlier sample
    ("linear", [0, 0, 0.5, 1, 1.4, 1.6, 2.5, np.nan]),  # -5 uses the nearest sample, no extrapolation
])
def test_methods_against_hand_values(method: str, expected: list[float]) -> None:
    out, n_bad = align(T_SRC, V_SRC, T_CLOCK, method, 6 * MS)
    np.testing.assert_allclose(out, expected, equal_nan=True)
    assert n_bad == int(np.isnan(expected).sum())
    assert out.dtype == np.float64


def test_tolerance_gap_and_exact_hits() -> None:
    # 3 ms tolerance: only clock times within 3 ms of their chosen sample survive
    out, n_bad = align(T_SRC, V_SRC, T_CLOCK, "previous", 3 * MS)
    np.testing.assert_allclose(out, [np.nan, 0, np.nan, 1, np.nan, np.nan, np.nan, np.nan], equal_nan=True)
    assert n_bad == 6
    out, n_bad = align(T_SRC, V_SRC, T_SRC, "linear", 0)  # exact hits need no tolerance
    assert out.tolist() == V_SRC.tolist() and n_bad == 0


def test_unsorted_and_duplicate_times() -> None:
    # written order: (10, 5.0), (0, 0.0), (10, 7.0), (20, 2.0): at t=10 the last written (7.0) wins
    t = np.array([10, 0, 10, 20]) * MS
    v = np.array([5.0, 0.0, 7.0, 2.0])
    for method, expected in (("previous", [0, 7, 7, 2]), ("nearest", [0, 7, 7, 2]), ("linear", [0, 7, 4.5, 2])):
        out, _ = align(t, v, np.array([0, 10, 15, 20]) * MS, method, 100 * MS)
        assert out.tolist() == expected, method


def test_two_dimensional_and_bool_and_integer_signals() -> None:
    v2 = np.stack([V_SRC, 10 * V_SRC], axis=1)
    out, n_bad = align(T_SRC, v2, T_CLOCK, "linear", 6 * MS)
    assert out.shape == (8, 2) and n_bad == 1
    np.testing.assert_allclose(out[:, 1], 10 * np.array([0, 0, 0.5, 1, 1.4, 1.6, 2.5, np.nan]), equal_nan=True)
    assert np.isnan(out[-1]).all()
    flags = np.array([True, False, True, False])
    out, n_bad = align(T_SRC, flags, T_SRC + 4 * MS, "linear", 6 * MS)  # bool: falls back to previous
    assert out.dtype == bool and out.tolist() == flags.tolist() and n_bad == 0
    out, n_bad = align(T_SRC, flags, T_CLOCK, "previous", 6 * MS)  # unaligned: float with NaN
    np.testing.assert_array_equal(out, [np.nan, 1, 1, 0, 0, 0, 1, np.nan])
    phase = np.array([0, 1, 1, 2], dtype=np.uint8)
    out, _ = align(T_SRC, phase, np.array([5, 15, 29]) * MS, "linear", 20 * MS)  # integers: previous
    assert out.tolist() == [0.0, 1.0, 1.0]


def test_empty_source_and_bad_input() -> None:
    out, n_bad = align(np.array([], dtype=np.int64), np.zeros((0, 3)), T_CLOCK, "previous", MS)
    assert out.shape == (8, 3) and np.isnan(out).all() and n_bad == 8
    with pytest.raises(SignalError, match="unknown alignment method 'cubic'"):
        align(T_SRC, V_SRC, T_CLOCK, "cubic", MS)
    with pytest.raises(SignalError, match=r"4 log times but values of shape \(3,\)"):
        align(T_SRC, V_SRC[:3], T_CLOCK, "previous", MS)
    with pytest.raises(SignalError, match="values of type <U1 cannot be aligned"):
        align(T_SRC, np.array(list("abcd")), T_CLOCK, "previous", MS)


def _loop_previous(t: list[int], v: list[float], tc: list[int], tol: int) -> list[float]:
    """Plain-Python reference: the last written sample at the latest time <= clock time."""
    out = []
    for c in tc:
        best = None
        for ti, vi in zip(t, v, strict=True):
            if ti <= c and (best is None or ti >= best[0]):
                best = (ti, vi)
        out.append(best[1] if best is not None and c - best[0] <= tol else float("nan"))
    return out


@given(st.lists(st.tuples(st.integers(0, 50), st.floats(-1, 1)), min_size=1, max_size=30),
       st.lists(st.integers(-10, 60), min_size=1, max_size=30), st.integers(0, 20))
@settings(max_examples=80, deadline=None)
def test_previous_matches_a_plain_loop(samples: list[tuple[int, float]], clock: list[int], tol: int) -> None:
    t = [s[0] for s in samples]
    v = [s[1] for s in samples]
    tc = sorted(set(clock))
    out, n_bad = align(np.array(t), np.array(v), np.array(tc), "previous", tol)
    ref = _loop_previous(t, v, tc, tol)
    np.testing.assert_array_equal(out, ref)
    assert n_bad == int(np.isnan(ref).sum())


def _loop_nearest_linear(t: list[int], v: list[float], tc: list[int], tol: int) -> tuple[list[float], list[float]]:
    """Plain-Python references for nearest (ties: earlier) and linear (nearest outside the range)."""
    last: dict[int, float] = {}
    for ti, vi in zip(t, v, strict=True):
        last[ti] = vi  # last written wins
    ts = sorted(last)
    near, lin = [], []
    for c in tc:
        best = min(ts, key=lambda ti: (abs(ti - c), ti))
        if abs(best - c) > tol:
            near.append(float("nan"))
            lin.append(float("nan"))
            continue
        near.append(last[best])
        before = [ti for ti in ts if ti <= c]
        after = [ti for ti in ts if ti > c]
        if before and after:
            a, b = before[-1], after[0]
            lin.append(last[a] + (c - a) / (b - a) * (last[b] - last[a]))
        else:
            lin.append(last[best])
    return near, lin


@given(st.lists(st.tuples(st.integers(0, 50), st.floats(-1, 1)), min_size=1, max_size=30),
       st.lists(st.integers(-10, 60), min_size=1, max_size=30), st.integers(0, 20))
@settings(max_examples=80, deadline=None)
def test_nearest_and_linear_match_a_plain_loop(samples: list[tuple[int, float]], clock: list[int], tol: int) -> None:
    t = np.array([s[0] for s in samples])
    v = np.array([s[1] for s in samples])
    tc = sorted(set(clock))
    near, lin = _loop_nearest_linear(t.tolist(), v.tolist(), tc, tol)
    np.testing.assert_array_equal(align(t, v, np.array(tc), "nearest", tol)[0], near)
    np.testing.assert_allclose(align(t, v, np.array(tc), "linear", tol)[0], lin, rtol=1e-12, atol=1e-15)


def test_source_nan_is_not_unaligned() -> None:
    v = np.array([0.0, np.nan, 2.0, 3.0])
    for clock in (T_SRC, T_SRC + MS):  # on the clock itself (fast path) and shifted
        out, n_bad = align(T_SRC, v, clock, "previous", 2 * MS)
        assert n_bad == 0 and np.isnan(out[1]) and out[2] == 2.0


# --- evaluate_signals and windows --------------------------------------------------------

TEMPLATE = """\
version: 1
experiment: t
runs: {path: logs, incumbent: inc}
alignment: {clock: /state, tolerance_s: 0.012}
signals:
  q: {topic: /state, field: q, unit: rad}
  p_c: {topic: /com, field: p_c, unit: m}
  p_c_ref: {topic: /com, field: p_c_ref, unit: m}
  err: {diff: [p_c, p_c_ref]}
  err_norm: {norm: err}
  angle: {topic: /base, field: pointing_angle, unit: rad, align: linear}
  z_b: {versine: angle}
  q7: {column: [q, 7]}
  in_fov: {topic: /ee, field: target_in_fov, unit: bool}
  phase: {topic: /phase, field: phase, tolerance_s: 1.0}
windows:
  operational: {signal: phase, equals: 1}
  early_op: {signal: phase, equals: 1, start_s: 0.06, end_s: 0.1}
  seen: {signal: in_fov}
  nothing: {signal: phase, equals: 7}
metrics:
  e99: {reducer: p99, signal: err_norm, window: operational}
  zb: {reducer: max, signal: z_b}
"""


def _template(tmp_path: Path, text: str = TEMPLATE):
    path = tmp_path / "t.yaml"
    path.write_text(text)
    return load_template(path)


def _logs(n: int = 20) -> dict[str, dict[str, np.ndarray]]:
    rng = np.random.default_rng(7)
    t = np.arange(n, dtype=np.int64) * 10 * MS  # 100 Hz clock
    return {
        "/state": {"log_time_ns": t, "q": rng.normal(size=(n, 14))},
        "/com": {"log_time_ns": t + MS, "p_c": rng.normal(size=(n, 3)), "p_c_ref": rng.normal(size=(n, 3))},
        "/base": {"log_time_ns": t[::2] + 2 * MS, "pointing_angle": rng.uniform(0, 1, size=(n + 1) // 2)},
        "/ee": {"log_time_ns": t, "target_in_fov": np.arange(n) % 3 == 0},
        "/phase": {"log_time_ns": np.array([0, 50, 120]) * MS, "phase": np.array([0, 1, 2], dtype=np.uint8)},
    }


class _Fetch:
    def __init__(self, logs: dict[str, dict[str, np.ndarray]]) -> None:
        self.logs = logs
        self.calls: list[tuple[str, list[str]]] = []

    def __call__(self, topic: str, fields: list[str]) -> dict[str, np.ndarray]:
        self.calls.append((topic, fields))
        arrays = self.logs[topic]
        return {"log_time_ns": arrays["log_time_ns"], **{f: arrays[f] for f in fields if f in arrays}}


def test_evaluate_signals_against_numpy(tmp_path: Path) -> None:
    logs = _logs()
    fetch = _Fetch(logs)
    sig = evaluate_signals(_template(tmp_path), fetch, source="run.mcap")
    # each topic once, with every field it feeds
    assert sorted(fetch.calls) == [("/base", ["pointing_angle"]), ("/com", ["p_c", "p_c_ref"]), ("/ee", ["target_in_fov"]),
                                   ("/phase", ["phase"]), ("/state", ["q"])]
    t = logs["/state"]["log_time_ns"]
    assert sig.t_ns.tolist() == t.tolist() and sig.t_s == pytest.approx(np.arange(20) * 0.01)
    np.testing.assert_array_equal(sig.values["q"], logs["/state"]["q"])
    # /com is 1 ms late: tick k takes sample k-1 (9 ms old, within 12 ms); tick 0 has none before it
    com = logs["/com"]
    err = np.vstack([np.full(3, np.nan), com["p_c"][:-1] - com["p_c_ref"][:-1]])
    np.testing.assert_allclose(sig.values["err"], err, equal_nan=True)
    np.testing.assert_allclose(sig.values["err_norm"], np.linalg.norm(err, axis=1), equal_nan=True)
    assert sig.n_unaligned["p_c"] == 1 and sig.n_unaligned["err_norm"] == 1 and sig.n_unaligned["q"] == 0
    # /base at 50 Hz, 2 ms late, linear: np.interp on the raw samples, nearest sample at the ends
    base = logs["/base"]
    angle = np.interp(t, base["log_time_ns"], base["pointing_angle"])
    np.testing.assert_allclose(sig.values["angle"], angle)
    np.testing.assert_allclose(sig.values["z_b"], 1 - np.cos(angle))
    np.testing.assert_array_equal(sig.values["q7"], logs["/state"]["q"][:, 7])
    assert sig.values["in_fov"].dtype == bool
    assert sig.values["phase"].tolist() == [0.0] * 5 + [1.0] * 7 + [2.0] * 8
    assert sig.units == {"q": "rad", "p_c": "m", "p_c_ref": "m", "err": "m", "err_norm": "m", "angle": "rad",
                         "z_b": "1", "q7": "rad", "in_fov": "bool", "phase": ""}


def test_windows_phase_time_intersection_and_empty(tmp_path: Path) -> None:
    template = _template(tmp_path)
    sig = evaluate_signals(template, _Fetch(_logs()), source="run.mcap")
    phase = sig.values["phase"]
    masks = {name: window_mask(sig, w) for name, w in template.windows.items() if name != "nothing"}
    np.testing.assert_array_equal(masks["operational"], phase == 1)
    assert np.flatnonzero(masks["early_op"]).tolist() == [6, 7, 8, 9]  # phase 1 on ticks 5..11, t in [0.06, 0.1)
    np.testing.assert_array_equal(masks["seen"], np.arange(20) % 3 == 0)
    assert masks["whole"].all()
    t_range = window_mask(sig, WindowSpec("mid", start_s=0.05, end_s=0.10))
    assert np.flatnonzero(t_range).tolist() == [5, 6, 7, 8, 9]
    with pytest.raises(SignalError) as err:
        window_mask(sig, template.windows["nothing"], source="run.mcap (run r1)")
    assert str(err.value) == ("run.mcap (run r1): window 'nothing' is empty (phase == 7 selects no sample of 20, "
                              "t = 0..0.19 s)")


def test_missing_topic_or_field_names_source_topic_field(tmp_path: Path) -> None:
    template = _template(tmp_path)
    logs = _logs()
    del logs["/ee"]
    with pytest.raises(SignalError) as err:
        evaluate_signals(template, _Fetch(logs), source="logs/a.mcap")
    assert str(err.value) == "logs/a.mcap: topic '/ee' (fields target_in_fov): not found: /ee"
    logs = _logs()
    del logs["/com"]["p_c_ref"]
    with pytest.raises(SignalError) as err:
        evaluate_signals(template, _Fetch(logs), source="logs/a.mcap")
    assert str(err.value) == "logs/a.mcap: topic '/com' has no field 'p_c_ref' (fields: p_c)"
    logs = _logs()
    logs["/state"] = {"log_time_ns": np.zeros(0, np.int64), "q": np.zeros((0, 14))}
    with pytest.raises(SignalError, match="logs/a.mcap: clock topic '/state' has no messages"):
        evaluate_signals(template, _Fetch(logs), source="logs/a.mcap")


def test_shape_errors(tmp_path: Path) -> None:
    logs = _logs()
    logs["/state"]["q"] = logs["/state"]["q"][:, :5]
    with pytest.raises(SignalError, match=r"a\.mcap: signal 'q7': column 7 of 'q', which has 5 columns \(0\.\.4\)"):
        evaluate_signals(_template(tmp_path), _Fetch(logs), source="a.mcap")
    text = TEMPLATE.replace("zb: {reducer: max, signal: z_b}", "zb: {reducer: max, signal: err}")
    with pytest.raises(TemplateError) as err:
        evaluate_signals(_template(tmp_path, text), _Fetch(_logs()), source="a.mcap")
    line = text.splitlines().index("  zb: {reducer: max, signal: err}") + 1
    assert str(err.value) == (f"{tmp_path / 't.yaml'}:{line}: metrics.zb.signal: signal 'err' is 2-D (3,) in a.mcap; "
                              "reducers take 1-D signals: use {column: [err, i]} or {norm: err}")
    text = TEMPLATE.replace("seen: {signal: in_fov}", "seen: {signal: q}")
    with pytest.raises(TemplateError) as err:
        evaluate_signals(_template(tmp_path, text), _Fetch(_logs()), source="a.mcap")
    line = text.splitlines().index("  seen: {signal: q}") + 1
    assert str(err.value) == (f"{tmp_path / 't.yaml'}:{line}: windows.seen.signal: signal 'q' is 2-D (14,) in a.mcap; "
                              "a window selects on 1-D signals: use {column: [q, i]} or {norm: q}")
    logs = _logs()
    logs["/com"]["p_c_ref"] = logs["/com"]["p_c_ref"][:, :2]
    with pytest.raises(SignalError, match=r"signal 'err': diff of 'p_c' \(3,\) and 'p_c_ref' \(2,\): shapes differ"):
        evaluate_signals(_template(tmp_path), _Fetch(logs), source="a.mcap")


def test_signals_is_plain_data() -> None:
    sig = Signals(t_ns=np.array([0, 1]), t_s=np.array([0.0, 1e-9]))
    assert sig.values == {} and sig.n_unaligned == {}


@given(st.lists(st.sampled_from([0.0, 1.0, 2.0, np.nan]), min_size=1, max_size=40),
       st.one_of(st.none(), st.floats(-0.1, 0.5)), st.one_of(st.none(), st.floats(0.0, 0.5)),
       st.sampled_from([None, 1.0, 0.0]))
@settings(max_examples=60, deadline=None)
def test_window_mask_is_the_intersection(phase: list[float], start: float | None, end: float | None,
                                         equals: float | None) -> None:
    n = len(phase)
    sig = Signals(t_ns=np.arange(n) * 10 * MS, t_s=np.arange(n) * 0.01, values={"phase": np.array(phase)})
    window = WindowSpec("w", signal="phase", equals=equals, start_s=start, end_s=end)
    expected = [
        (p == equals if equals is not None else (p == p and p != 0))
        and (start is None or t >= start) and (end is None or t < end)
        for p, t in zip(phase, sig.t_s, strict=True)
    ]
    if not any(expected):
        with pytest.raises(SignalError, match="window 'w' is empty"):
            window_mask(sig, window, source="x.mcap")
    else:
        assert window_mask(sig, window, source="x.mcap").tolist() == expected


# --- through a real MCAP file and the ingest layer -----------------------------------------

def _write_json_mcap(path: Path) -> None:
    import json

    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema(name="S", encoding="jsonschema", data=b"{}")
        state = w.register_channel(topic="/state", message_encoding="json", schema_id=sid)
        phase = w.register_channel(topic="/phase", message_encoding="json", schema_id=sid)
        for i in range(10):
            w.add_message(state, log_time=i * 10 * MS, publish_time=i * 10 * MS,
                          data=json.dumps({"x": [i, 2 * i, 3.5], "ok": i % 2 == 0}).encode())
        for i, p in ((0, 0), (3, 1), (8, 2)):  # 1 ns after the clock ticks 0, 3, 8
            w.add_message(phase, log_time=i * 10 * MS + 1, publish_time=0, data=json.dumps({"phase": p}).encode())
        w.finish()


MCAP_TEMPLATE = """\
version: 1
experiment: t
runs: {path: logs, incumbent: inc}
alignment: {clock: /state, tolerance_s: 0.001}
signals:
  x: {topic: /state, field: x, unit: m}
  x_norm: {norm: x}
  ok: {topic: /state, field: ok, unit: bool}
  phase: {topic: /phase, field: phase, tolerance_s: 1.0}
windows:
  operational: {signal: phase, equals: 1}
metrics:
  x_max: {reducer: max, signal: x_norm, window: operational}
"""


def test_through_a_real_mcap_with_arrays_or_one_read(tmp_path: Path) -> None:
    ingest = pytest.importorskip("analysis.ingest")
    mcap_path = tmp_path / "run.mcap"
    _write_json_mcap(mcap_path)
    template = _template(tmp_path, MCAP_TEMPLATE)
    log = ingest.open_log(mcap_path, cache_dir=False)
    one = evaluate_signals(template, log.arrays, source=str(mcap_path))
    two = evaluate_signals(template, log.arrays, source=str(mcap_path), read=log.read)
    x = np.array([[i, 2 * i, 3.5] for i in range(10)], dtype=float)
    for sig in (one, two):
        np.testing.assert_array_equal(sig.values["x"], x)
        np.testing.assert_allclose(sig.values["x_norm"], [np.sqrt(i * i + 4 * i * i + 12.25) for i in range(10)])
        assert sig.values["ok"].tolist() == [i % 2 == 0 for i in range(10)]
        # previous: tick 0 has no phase sample at or before it (the first is 1 ns late)
        np.testing.assert_array_equal(sig.values["phase"], [np.nan, 0, 0, 0, 1, 1, 1, 1, 1, 2])
        assert sig.n_unaligned["phase"] == 1
        assert window_mask(sig, template.windows["operational"]).tolist() == [False] * 4 + [True] * 5 + [False]
    broken = _template(tmp_path, MCAP_TEMPLATE.replace("field: ok,", "field: okk,"))
    for kwargs in ({}, {"read": log.read}):
        with pytest.raises(SignalError) as err:
            evaluate_signals(broken, log.arrays, source=str(mcap_path), **kwargs)
        message = str(err.value)
        assert message.startswith(f"{mcap_path}: ") and "/state" in message and "okk" in message
        assert "\n" not in message


def test_angle_from_first_is_the_rotation_from_the_first_finite_orientation() -> None:
    """A yaw sweep about z whose first sample is missing: the angle from the first finite
    orientation equals |yaw - yaw_1| (the hand-derived case)."""
    from analysis.checkin.signals import DERIVED
    from analysis.schema.template import SignalSpec

    yaw = np.linspace(0.2, 2.5, 30)
    q = np.column_stack([np.zeros(30), np.zeros(30), np.sin(yaw / 2), np.cos(yaw / 2)])
    q[0] = np.nan
    q[7] *= -1  # q and -q are one rotation
    spec = SignalSpec(name="turned", kind="angle_from_first", inputs=("q",))
    got = DERIVED["angle_from_first"](spec, [q])
    assert np.isnan(got[0]) and np.allclose(got[1:], np.abs(yaw[1:] - yaw[1]), atol=1e-12)
    assert np.isnan(DERIVED["angle_from_first"](spec, [np.full((3, 4), np.nan)])).all()
