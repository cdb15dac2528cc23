"""Template schema: a valid round trip, and one test per kind of error with its full message."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from analysis.errors import CheckinError
from analysis.provenance import sha256_file
from analysis.schema.claims import ClaimSpec, Evidence, Gate, Improve, load_claims
from analysis.schema.template import MetricSpec, SignalSpec, TemplateError, WindowSpec, load_template
from analysis.yamlio import YamlError

BASE = """\
version: 1
experiment: demo_inspection
title: "Demo inspection pass"
runs:
  path: logs/demo
  regime_keys: [targeting]
  incumbent: incumbent
alignment:
  clock: /breve/state
  tolerance_s: 0.015
signals:
  q: {topic: /breve/state, field: q, unit: rad}
  p_c: {topic: /breve/com, field: p_c, unit: m}
  p_c_ref: {topic: /breve/com, field: p_c_ref, unit: m}
  p_c_err: {diff: [p_c, p_c_ref]}
  p_c_err_norm: {norm: p_c_err}
  pointing_angle: {topic: /breve/base, field: pointing_angle, unit: rad}
  z_b: {versine: pointing_angle}
  q_arm0: {column: [q, 7]}
  in_fov: {topic: /breve/ee, field: target_in_fov, unit: bool}
  phase: {topic: /breve/mission/phase, field: phase, align: previous, tolerance_s: 0.5}
  s_min_J: {topic: /breve/witness, field: s_min_j, description: "smallest singular value of J_oplus"}
windows:
  operational: {signal: phase, equals: 1}
  first_10s: {start_s: 0, end_s: 10}
metrics:
  pe_p99: {reducer: p99, signal: p_c_err_norm, window: operational, description: "COM error p99"}
  s_min_J_frac_below: {reducer: frac_below, signal: s_min_J, window: operational, floor: 0.025}
  s_min_J_min: {reducer: min, signal: s_min_J}
  coverage: {reducer: coverage, signal: in_fov, window: operational}
  z_b_p99: {reducer: p99.9, signal: z_b, unit: "1"}
witnesses:
  model: {urdf: breve.urdf, root: free_flyer, ee_frame: camera}
  q: q
  compare: {s_min_J: s_min_J, p_c: p_c}
  tolerance: {s_min_J: 1.0e-6, p_c: 1.0e-9}
  window: operational
figures:
  com_error:
    signal: p_c_err_norm
    title: "COM position error"
    shade: operational
    hlines: [{y: 0.025, label: "safety floor"}]
outputs:
  summary: [pe_p99, s_min_J_min]
claims:
  - id: low_onset_beats_incumbent
    candidate: low_onset
    regime: {targeting: on}
    improves:
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: z_b_p99, op: "<=", relative: 1.5}
    evidence: {min_samples: 500}
"""


def _write(tmp_path: Path, text: str, name: str = "t.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _edit(old: str, new: str, text: str = BASE) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def _line(text: str, needle: str) -> int:
    hits = [i + 1 for i, row in enumerate(text.splitlines()) if needle in row]
    assert len(hits) == 1, needle
    return hits[0]


def test_valid_template_round_trip(tmp_path: Path) -> None:
    path = _write(tmp_path, BASE)
    t = load_template(path)
    assert t.path == path and t.sha256 == sha256_file(path)
    assert (t.experiment, t.title, t.output_root) == ("demo_inspection", "Demo inspection pass", "logs")
    # no demo names as defaults: without `metadata` a run is named by its file, without
    # `regime_keys` there are no regime columns
    assert t.runs.glob == "*.mcap" and t.runs.metadata is None and t.runs.regime_keys == ("targeting",)
    bare = load_template(_write(tmp_path, BASE.replace("  regime_keys: [targeting]\n", "").split("claims:")[0], "bare.yaml"))
    assert bare.runs.regime_keys == () and bare.claims == ()
    assert (t.runs.variant_key, t.runs.seed_key, t.runs.demo_campaign) == ("variant", "seed", None)
    assert (t.alignment.clock, t.alignment.method, t.alignment.tolerance_s) == ("/breve/state", "previous", 0.015)
    # dependency order: every input before its user
    order = list(t.signals)
    for spec in t.signals.values():
        assert all(order.index(i) < order.index(spec.name) for i in spec.inputs)
    assert t.signals["p_c_err"] == SignalSpec("p_c_err", "diff", inputs=("p_c", "p_c_ref"), unit="m")
    assert t.signals["p_c_err_norm"].unit == "m" and t.signals["z_b"].unit == "1"
    assert t.signals["q_arm0"] == SignalSpec("q_arm0", "column", inputs=("q",), index=7, unit="rad")
    assert t.signals["phase"] == SignalSpec("phase", "topic", topic="/breve/mission/phase", field="phase", unit="",
                                            align="previous", tolerance_s=0.5)
    assert t.signals["s_min_J"].description == "smallest singular value of J_oplus"
    assert t.windows == {
        "operational": WindowSpec("operational", signal="phase", equals=1.0),
        "first_10s": WindowSpec("first_10s", start_s=0.0, end_s=10.0),
        "whole": WindowSpec("whole"),
    }
    assert t.metrics["pe_p99"] == MetricSpec("pe_p99", "p99", "p_c_err_norm", "operational", {}, "m", "COM error p99")
    assert t.metrics["s_min_J_frac_below"].params == {"floor": 0.025} and t.metrics["s_min_J_frac_below"].unit == "1"
    assert t.metrics["s_min_J_min"].window == "whole" and t.metrics["s_min_J_min"].unit == ""
    assert t.metrics["z_b_p99"].unit == "1" and t.metrics["coverage"].unit == "1"
    assert t.witnesses is not None and t.witnesses.tolerance == {"s_min_J": 1e-6, "p_c": 1e-9}
    assert (t.witnesses.q_signal, t.witnesses.collapse_floor, t.witnesses.window) == ("q", 0.025, "operational")
    fig = t.figures["com_error"]
    assert (fig.kind, fig.ylabel, fig.yscale, fig.shade, fig.hlines) == ("overlay", "m", "linear", "operational",
                                                                         ((0.025, "safety floor"),))
    assert t.summary == ("pe_p99", "s_min_J_min")
    assert t.claims == (ClaimSpec(
        id="low_onset_beats_incumbent", candidate="low_onset", incumbent="incumbent", regime={"targeting": "on"},
        improves=(Improve("pe_p99", "lower"),),
        gates=(Gate("s_min_J_frac_below", "<=", 0.05, None), Gate("z_b_p99", "<=", None, 1.5)),
        evidence=Evidence(min_samples=500, confidence=0.95, min_runs=3), description="",
        line=_line(BASE, "- id: low_onset"),
    ),)
    assert t.claims_file is None


def test_defaults_when_sections_are_left_out(tmp_path: Path) -> None:
    text = BASE.split("witnesses:")[0]
    t = load_template(_write(tmp_path, text))
    assert t.witnesses is None and t.figures == {} and t.claims == ()
    assert t.summary == tuple(t.metrics)  # default: every metric


def test_claims_file_relative_to_the_template(tmp_path: Path) -> None:
    text = BASE.split("claims:")[0] + "claims_file: claims.yaml\n"
    (tmp_path / "claims.yaml").write_text(
        "version: 1\nclaims:\n  - id: c1\n    candidate: low_onset\n    incumbent: other\n"
        "    regime: {targeting: off}\n    gates: [{metric: coverage, op: '>=', value: 0.99}]\n")
    t = load_template(_write(tmp_path, text))
    assert t.claims_file == tmp_path / "claims.yaml"
    (claim,) = t.claims
    assert (claim.id, claim.incumbent, claim.regime, claim.line) == ("c1", "other", {"targeting": "off"}, 3)
    assert load_claims(tmp_path / "claims.yaml", t.claim_scope) == t.claims
    # a check-in folder holds the copies as template.yaml + claims.yaml, whatever the names were
    checkin = tmp_path / "checkin"
    checkin.mkdir()
    (checkin / "template.yaml").write_text(text.replace("claims_file: claims.yaml", "claims_file: ../c/mine.yaml"))
    (checkin / "claims.yaml").write_bytes((tmp_path / "claims.yaml").read_bytes())
    copy_ = load_template(checkin / "template.yaml", claims_file=checkin / "claims.yaml")
    assert copy_.claims == t.claims and copy_.claims_file == checkin / "claims.yaml"
    # a bare list is a claims file too; its errors name that file
    bad = tmp_path / "bad_claims.yaml"
    bad.write_text("- id: c2\n  candidate: low_onset\n  regime: {targeting: on}\n"
                   "  improves: [{metric: pe_p98, direction: lower}]\n")
    with pytest.raises(TemplateError) as err:
        load_claims(bad, t.claim_scope)
    assert str(err.value) == (f"{bad}:4: [0].improves[0].metric: unknown metric 'pe_p98' (did you mean 'pe_p99'?); "
                              "metrics: pe_p99, s_min_J_frac_below, s_min_J_min, coverage, z_b_p99")


def _error(tmp_path: Path, text: str) -> str:
    path = _write(tmp_path, text)
    with pytest.raises(TemplateError) as err:
        load_template(path)
    assert isinstance(err.value, YamlError) and isinstance(err.value, CheckinError)
    assert "\n" not in str(err.value)
    return str(err.value)


# (old, new, line needle or None for the line of `new`, expected message after "file:line: ")
CASES = {
    "version": ("version: 1", "version: 2", None,
                "version: unsupported template version 2; this tool reads version 1"),
    "unknown_top_key": ('title: "Demo inspection pass"', 'titel: "Demo"', None,
                        "titel: unknown key 'titel' (did you mean 'title'?); valid keys: version, experiment, title, "
                        "description, runs, alignment, signals, windows, metrics, witnesses, figures, outputs, claims, claims_file"),
    "unknown_nested_key": ("q: {topic: /breve/state, field: q, unit: rad}", "q: {topic: /breve/state, field: q, unti: rad}",
                           None, "signals.q.unti: unknown key 'unti' (did you mean 'unit'?); valid keys: topic, field, "
                           "diff, norm, versine, column, stack, angle_between, angle_from_first, witness, names, select, time, unit, description, align, tolerance_s, hold"),
    "wrong_type": ("tolerance_s: 0.015", "tolerance_s: fast", None,
                   "alignment.tolerance_s: expected a number, got 'fast' (a string)"),
    "bad_choice": ("clock: /breve/state", "clock: /breve/state\n  method: lineer", "method: lineer",
                   "alignment.method: 'lineer' is not one of previous, nearest, linear (did you mean 'linear'?)"),
    "missing_required": ("  incumbent: incumbent\n", "", "runs:",
                         "runs: missing required key 'incumbent' (the variant every other is compared with)"),
    "bad_experiment": ("experiment: demo_inspection", "experiment: demo/inspection", None,
                       "experiment: 'demo/inspection' must match [A-Za-z0-9_-]+ (it names a folder)"),
    "unknown_signal": ("{diff: [p_c, p_c_ref]}", "{diff: [p_c, p_c_rf]}", None,
                       "signals.p_c_err.diff[1]: unknown signal 'p_c_rf' (did you mean 'p_c_ref'?); signals: q, p_c, "
                       "p_c_ref, p_c_err, p_c_err_norm, pointing_angle, z_b, q_arm0, in_fov, phase, s_min_J"),
    "cycle": ("p_c_err: {diff: [p_c, p_c_ref]}", "p_c_err: {diff: [p_c, loop]}\n  loop: {norm: p_c_err_norm}",
              "p_c_err: {diff", "signals.p_c_err: signals form a cycle: p_c_err -> loop -> p_c_err_norm -> p_c_err"),
    "no_source": ("z_b: {versine: pointing_angle}", "z_b: {unit: '1'}", None,
                  "signals.z_b: needs exactly one source (topic, diff, norm, versine, column, stack, angle_between, angle_from_first, witness); has none"),
    "two_sources": ("z_b: {versine: pointing_angle}", "z_b: {versine: pointing_angle, norm: p_c_err}", None,
                    "signals.z_b: needs exactly one source (topic, diff, norm, versine, column, stack, angle_between, angle_from_first, witness); has norm, versine"),
    "topic_without_field": ("p_c: {topic: /breve/com, field: p_c, unit: m}", "p_c: {topic: /breve/com, unit: m}", None,
                            "signals.p_c: missing required key 'field' (the logged field of the topic; dotted for nested)"),
    "align_on_derived": ("z_b: {versine: pointing_angle}", "z_b: {versine: pointing_angle, align: nearest}", None,
                         "signals.z_b.align: 'align' applies to topic signals only; 'z_b' is derived (versine)"),
    "bad_column": ("{column: [q, 7]}", "{column: [q, -1]}", None,
                   "signals.q_arm0.column: expected [signal, index] with index an integer >= 0, got ['q', -1]"),
    "column_of_1d": ("{column: [q, 7]}", "{column: [p_c_err_norm, 0]}", None,
                     "signals.q_arm0.column[0]: column of 'p_c_err_norm', which is 1-D (a norm or a column); "
                     "column needs a 2-D signal"),
    "window_equals_without_signal": ("operational: {signal: phase, equals: 1}", "operational: {equals: 1}", None,
                                     "windows.operational.equals: 'equals' needs 'signal' (the signal compared with it)"),
    "window_unknown_signal": ("operational: {signal: phase, equals: 1}", "operational: {signal: phse, equals: 1}", None,
                              "windows.operational.signal: unknown signal 'phse' (did you mean 'phase'?); signals: q, "
                              "p_c, p_c_ref, p_c_err, p_c_err_norm, pointing_angle, z_b, q_arm0, in_fov, phase, s_min_J"),
    "window_empty_range": ("{start_s: 0, end_s: 10}", "{start_s: 10, end_s: 10}", None,
                           "windows.first_10s.end_s: end_s 10 must be after start_s 10"),
    "unknown_reducer": ("{reducer: min, signal: s_min_J}", "{reducer: mni, signal: s_min_J}", None,
                        "metrics.s_min_J_min.reducer: unknown reducer 'mni' (did you mean 'min'?); valid: mean, median, "
                        "rms, std, min, max, max_abs, first, final, t_at_min_s, t_at_max_s, frac_below, frac_above, "
                        "time_below_s, time_above_s, longest_below_s, longest_above_s, excursions_below, duration_s, count, "
                        "coverage, integral, or a percentile pNN / pNN.N (e.g. p99, p99.9)"),
    "metric_unknown_signal": ("{reducer: min, signal: s_min_J}", "{reducer: min, signal: s_min_j}", None,
                              "metrics.s_min_J_min.signal: unknown signal 's_min_j' (did you mean 's_min_J'?); signals: "
                              "q, p_c, p_c_ref, p_c_err, p_c_err_norm, pointing_angle, z_b, q_arm0, in_fov, phase, s_min_J"),
    "metric_unknown_window": ("{reducer: min, signal: s_min_J}", "{reducer: min, signal: s_min_J, window: operationl}",
                              None, "metrics.s_min_J_min.window: unknown window 'operationl' (did you mean "
                              "'operational'?); windows: operational, first_10s, whole"),
    "reducer_param_missing": ("window: operational, floor: 0.025}", "window: operational}", "s_min_J_frac_below:",
                              "metrics.s_min_J_frac_below: missing required key 'floor' (the threshold, in the signal's unit)"),
    "reducer_param_unknown": ("{reducer: min, signal: s_min_J}", "{reducer: min, signal: s_min_J, floor: 0.1}", None,
                              "metrics.s_min_J_min.floor: unknown key 'floor'; valid keys: reducer, signal, window, "
                              "unit, description, direction, min_coverage"),
    "reducer_param_misspelt": ("window: operational, floor: 0.025}", "window: operational, flor: 0.025}", None,
                               "metrics.s_min_J_frac_below.flor: unknown key 'flor' (did you mean 'floor'?); valid keys: "
                               "reducer, signal, window, unit, description, direction, min_coverage, floor"),
    "figure_unknown_signal": ("    signal: p_c_err_norm\n", "    signal: p_c_err_nrm\n", "signal: p_c_err_nrm",
                              "figures.com_error.signal: unknown signal 'p_c_err_nrm' (did you mean 'p_c_err_norm'?); "
                              "signals: q, p_c, p_c_ref, p_c_err, p_c_err_norm, pointing_angle, z_b, q_arm0, in_fov, "
                              "phase, s_min_J"),
    "figure_unknown_window": ("    shade: operational\n", "    shade: first_10\n", "shade: first_10",
                              "figures.com_error.shade: unknown window 'first_10' (did you mean 'first_10s'?); windows: "
                              "operational, first_10s, whole"),
    "figure_bad_kind": ("    title: \"COM position error\"\n", "    kind: overlap\n", "kind: overlap",
                        "figures.com_error.kind: 'overlap' is not one of overlay (did you mean 'overlay'?)"),
    "metric_bad_direction": ("{reducer: min, signal: s_min_J}", "{reducer: min, signal: s_min_J, direction: up}", None,
                             "metrics.s_min_J_min.direction: 'up' is not one of lower, higher"),
    "figure_headline_not_bool": ("    shade: operational\n", "    shade: operational\n    headline: yes please\n",
                                 "headline: yes please",
                                 "figures.com_error.headline: expected true/false, got 'yes please' (a string)"),
    "figure_two_headlines": ("    shade: operational\n", "    shade: operational\n    headline: true\n"
                             "  again:\n    signal: z_b\n    headline: True\n", "headline: True",
                             "figures.again.headline: figure 'com_error' is the headline already; mark one figure "
                             "headline: true"),
    "figure_bad_seeds": ("    shade: operational\n", "    shade: operational\n    seeds: all\n", "seeds: all",
                         "figures.com_error.seeds: 'all' is not one of band, lines"),
    "summary_unknown_metric": ("summary: [pe_p99, s_min_J_min]", "summary: [pe_p99, s_min_J_mn]", None,
                               "outputs.summary[1]: unknown metric 's_min_J_mn' (did you mean 's_min_J_min'?); metrics: "
                               "pe_p99, s_min_J_frac_below, s_min_J_min, coverage, z_b_p99"),
    "witness_unknown_quantity": ("compare: {s_min_J: s_min_J, p_c: p_c}", "compare: {s_min_j: s_min_J, p_c: p_c}", None,
                                 "witnesses.compare.s_min_j: unknown witness quantity 's_min_j' (did you mean "
                                 "'s_min_J'?); witness quantities: p_c, s_min_J, cond_J, manipulability, reach, ee_position, ee_quaternion, s_min_G, cond_G"),
    "claim_unknown_metric": ("{metric: pe_p99, direction: lower}", "{metric: pe_p9, direction: lower}", None,
                             "claims[0].improves[0].metric: unknown metric 'pe_p9' (did you mean 'pe_p99'?); metrics: "
                             "pe_p99, s_min_J_frac_below, s_min_J_min, coverage, z_b_p99"),
    "claim_bad_direction": ("{metric: pe_p99, direction: lower}", "{metric: pe_p99, direction: lowr}", None,
                            "claims[0].improves[0].direction: 'lowr' is not one of lower, higher (did you mean 'lower'?)"),
    "gate_both": ('op: "<=", value: 0.05}', 'op: "<=", value: 0.05, relative: 2}', None,
                  "claims[0].gates[0]: a gate needs exactly one of 'value' (absolute) or 'relative' (factor on the "
                  "incumbent); has both"),
    "gate_neither": ('op: "<=", value: 0.05}', 'op: "<="}', None,
                     "claims[0].gates[0]: a gate needs exactly one of 'value' (absolute) or 'relative' (factor on the "
                     "incumbent); has neither"),
    "gate_bad_op": ('op: "<=", value: 0.05}', 'op: "=<", value: 0.05}', None,
                    "claims[0].gates[0].op: '=<' is not one of <=, <, >=, > (did you mean '<'?)"),
    "candidate_is_incumbent": ("candidate: low_onset", "candidate: incumbent", None,
                               "claims[0].candidate: candidate 'incumbent' is the incumbent; a claim compares two variants"),
    "claim_unknown_regime_key": ("regime: {targeting: on}", "regime: {targetting: on}", None,
                                 "claims[0].regime.targetting: unknown regime key 'targetting' (did you mean "
                                 "'targeting'?); regime keys: targeting"),
    "claim_without_regime": ("    regime: {targeting: on}\n", "", "- id: low_onset",
                             "claims[0]: missing required key 'regime': the template declares regime keys (targeting), so a claim "
                             "says the regime it will fly in, e.g. {targeting: <value>}"),
    "claims_and_file": ("claims:\n", "claims_file: c.yaml\nclaims:\n", "claims_file: c.yaml",
                        "claims_file: give claims inline ('claims') or in a file ('claims_file'), not both"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_template_errors_name_file_line_path_and_suggest(tmp_path: Path, case: str) -> None:
    old, new, needle, message = CASES[case]
    text = _edit(old, new)
    line = _line(text, needle or new.strip().split("\n")[0])
    assert _error(tmp_path, text) == f"{tmp_path / 't.yaml'}:{line}: {message}"


def test_missing_claims_file_and_unreadable_template(tmp_path: Path) -> None:
    text = BASE.split("claims:")[0] + "claims_file: nowhere.yaml\n"
    line = _line(text, "claims_file:")
    assert _error(tmp_path, text) == (f"{tmp_path / 't.yaml'}:{line}: claims_file: claims file "
                                      f"{tmp_path / 'nowhere.yaml'} not found (relative to the template's folder)")
    with pytest.raises(TemplateError, match=r"missing\.yaml: cannot read"):
        load_template(tmp_path / "missing.yaml")
    assert _error(tmp_path, "- a\n- b\n") == f"{tmp_path / 't.yaml'}:1: <top level>: expected a mapping (a check-in template), got a list"


def test_regime_values_are_strings(tmp_path: Path) -> None:
    text = _edit("regime: {targeting: on}", "regime: {targeting: off}")
    assert load_template(_write(tmp_path, text)).claims[0].regime == {"targeting": "off"}
    text = _edit("regime_keys: [targeting]", "regime_keys: [targeting, rate]")
    text = _edit("regime: {targeting: on}", "regime: {targeting: yes, rate: 100}", text)
    assert load_template(_write(tmp_path, text)).claims[0].regime == {"targeting": "on", "rate": "100"}


def test_the_demo_template_loads() -> None:
    path = Path(__file__).resolve().parents[2] / "analysis_YAMLs" / "templates" / "checkin.yaml"
    if not path.is_file():
        pytest.skip("no demo template yet")
    t = load_template(path)
    assert t.runs.incumbent in {c.incumbent for c in t.claims} | {t.runs.incumbent}
    for m in t.metrics.values():
        assert m.signal in t.signals and m.window in t.windows


def _paths(data: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, prefix + (i,))
    return out


_BASE_DATA = yaml.safe_load(BASE)
_BASE_PATHS = _paths(_BASE_DATA)
_junk = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True), st.text(max_size=6),
              st.sampled_from(["p_c", "whole", "operational", "p99", "floor", "lower", "<=", "q", "1"])),
    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(
        ["signal", "floor", "reducer", "topic", "field", "norm", "value", "relative", "y", "x"]), inner, max_size=3)),
    max_leaves=6,
)


@given(st.sampled_from(_BASE_PATHS), _junk, st.booleans())
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_any_mutation_is_a_template_error_or_loads(tmp_path: Path, where: tuple, junk: object, delete: bool) -> None:
    data = copy.deepcopy(_BASE_DATA)
    parent = data
    for key in where[:-1]:
        parent = parent[key]
    if delete and isinstance(parent, dict):
        del parent[where[-1]]
    else:
        parent[where[-1]] = junk
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    try:
        load_template(path)
    except TemplateError as err:
        assert str(err).startswith(f"{path}") and "\n" not in str(err)
