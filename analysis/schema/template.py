"""The check-in template: a YAML file read into frozen dataclasses, fully validated first.

:func:`load_template` reads ``checkin.yaml`` (see docs/template.md for every key) and checks
everything before any log is opened: unknown keys at any level, types, required keys,
references between sections (signals -> signals, metrics -> reducers / signals / windows,
figures -> signals / windows, summary and claims -> metrics), signal cycles, reducer
parameters, claim gates. Each problem is one :class:`TemplateError` naming the file, the
line, the key path and, where it helps, the nearest valid name.

Signals come out in dependency order (the inputs of a derived signal before it), so the
signal evaluator can compute them in one pass.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from analysis.provenance import sha256_file
from analysis.schema.claims import ClaimScope, ClaimSpec, load_claims, parse_claims
from analysis.schema.common import (
    TemplateError,
    check_mapping,
    coverage_check,
    fail,
    finite,
    mapping_of,
    name_check,
    one_line,
    positive,
    printable,
    ref,
    tolerance_check,
)
from analysis.schema.reducers import ReducerError, check_params, get_reducer
from analysis.yamlio import Field, Path_, YamlDoc, YamlError, load_yaml
from analysis.yamlio import suggest as suggest_name

#: The template format this code reads.
TEMPLATE_VERSION = 1
#: Alignment methods (see analysis.checkin.signals.align).
ALIGN_METHODS = ("previous", "nearest", "linear")
#: Figure kinds; keep in step with analysis.plots.overlay.FIGURE_KINDS (not imported here so
#: reading a template does not import matplotlib).
FIGURE_KINDS = ("overlay",)
#: Quantities the witness check recomputes from q (analysis.robot batch_witnesses); the last
#: two only for a free-flyer root (Gamma, the coordinated-velocity map, needs a floating base).
WITNESS_QUANTITIES = ("p_c", "s_min_J", "cond_J", "manipulability", "reach", "ee_position", "ee_quaternion",
                      "s_min_G", "cond_G")
FREE_FLYER_ONLY = ("s_min_G", "cond_G")
#: keys of witnesses.model (analysis.robot.RobotConfig.from_mapping checks their values)
MODEL_KEYS = ("urdf", "root", "ee_frame", "joints", "locked", "reach_origin", "home", "name")
#: The window every metric uses unless it names another; defined implicitly when absent.
WHOLE = "whole"
#: Columns of every metric record (analysis.contract.records.MetricRecord): a regime key, which
#: becomes a column of its own in metrics.csv/.parquet, cannot take one of these names.
RECORD_COLUMNS = ("run", "variant", "seed", "metric", "value", "unit", "reducer", "params", "signal", "window",
                  "n", "n_nonfinite", "status", "coverage", "min_coverage")
#: The template-wide coverage threshold (``alignment.min_coverage``): a metric whose window had a
#: value at fewer of its clock samples than this fraction is low-coverage.
DEFAULT_MIN_COVERAGE = 0.95

# --- the parsed template ---------------------------------------------------------------

@dataclass(frozen=True)
class RunsSpec:
    """Where the logs are and how their metadata names variant, seed and regime."""

    path: str
    glob: str
    metadata: str | None
    variant_key: str
    seed_key: str
    regime_keys: tuple[str, ...]
    incumbent: str
    demo_campaign: str | None


@dataclass(frozen=True)
class AlignmentSpec:
    """The common time base: the clock topic's times (its log times, or the stamp field
    ``time`` names), the default method, the template-wide tolerance (None: each signal's
    own, from its topic's rate; :func:`analysis.checkin.alignment.alignment_rule`) and the
    coverage a metric needs (``min_coverage``)."""

    clock: str
    method: str
    tolerance_s: float | None = None
    time: str | None = None
    min_coverage: float = DEFAULT_MIN_COVERAGE


@dataclass(frozen=True)
class SignalSpec:
    """One signal: a logged field (``kind == "topic"``) or derived from other signals.

    ``kind`` is one of ``topic``, ``diff`` (inputs a, b: a - b), ``norm`` (Euclidean norm over
    the last axis), ``versine`` (1 - cos), ``column`` (column ``index`` of a 2-D signal),
    ``stack`` (1-D inputs side by side: (N, k)), ``angle_between`` (the rotation angle between
    two quaternion signals, x y z w), ``angle_from_first`` (the rotation angle of a quaternion signal
    from its first finite sample in the run), ``witness`` (a quantity recomputed from the logged
    configuration with the robot's model, ``witness`` naming it; inputs: the witness check's
    signals).

    A topic signal's ``field`` is a leaf (``pose.position.x``) or a struct or fixed array of
    numbers (``pose.position``: its leaves side by side, (N, 3)). With ``names`` (the topic's
    field holding element names, e.g. JointState ``name``), ``select`` picks elements of
    ``field`` by name: one name gives (N,), a list (N, k); a name a message lacks is NaN there.
    ``time`` names a stamp field (``header.stamp``: sec + nanosec, or an integer in ns) whose
    times replace the log times. ``align``, ``tolerance_s`` and ``hold`` (true: a state held
    until it changes; false: sampled, even a text or a one-shot topic) override the alignment
    rule. ``unit`` is resolved (a derived signal's from its inputs unless given).
    """

    name: str
    kind: str
    topic: str | None = None
    field: str | None = None
    inputs: tuple[str, ...] = ()
    index: int | None = None
    unit: str = ""
    align: str | None = None
    tolerance_s: float | None = None
    description: str = ""
    names: str | None = None
    select: tuple[str, ...] | None = None
    select_one: bool = False
    time: str | None = None
    witness: str | None = None
    hold: bool | None = None

    @property
    def source(self) -> tuple[str, str]:
        """``(topic, field)`` of a topic signal (a derived signal has none: ValueError)."""
        if self.topic is None or self.field is None:
            raise ValueError(f"signal '{self.name}' is derived ({self.kind}); it has no topic")
        return self.topic, self.field


@dataclass(frozen=True)
class WindowSpec:
    """Clock samples where ``signal == equals`` (a number or a string), or where it is one of
    ``in_`` (or, with neither, where the signal is true / non-zero), and
    ``start_s <= t_s < end_s``; unset parts do not restrict."""

    name: str
    signal: str | None = None
    equals: float | str | None = None
    in_: tuple[float | str, ...] | None = None
    start_s: float | None = None
    end_s: float | None = None


@dataclass(frozen=True)
class MetricSpec:
    """One number per run: ``reducer`` over ``signal`` in ``window`` with ``params``.

    ``unit`` is the override from the template or the reducer's unit rule applied to the
    signal's unit. ``min_coverage`` is the metric's own threshold or the template's
    (``alignment.min_coverage``).
    """

    name: str
    reducer: str
    signal: str
    window: str
    params: dict[str, Any]
    unit: str
    description: str = ""
    direction: str | None = None
    min_coverage: float = DEFAULT_MIN_COVERAGE


@dataclass(frozen=True)
class WitnessSpec:
    """Recompute witnesses from the logged configuration with the robot's own model and compare
    them with the logged ones.

    ``model`` is the ``witnesses.model`` mapping as written (the robot: URDF, root, EE frame,
    joints; :meth:`analysis.robot.RobotConfig.from_mapping` reads it, against ``model_dir``,
    the template's folder). ``q_signal`` holds the configuration: the model's whole q, or, with
    ``joints``, one column per named joint (``base_position`` / ``base_orientation`` then give a
    free flyer's base pose). ``rows`` picks the task Jacobian's rows for s_min_J (``full`` or
    ``position``).
    """

    q_signal: str
    compare: dict[str, str]
    tolerance: dict[str, float]
    collapse_floor: float
    window: str
    model: dict[str, Any] = field(default_factory=dict)
    model_dir: Path = Path(".")
    joints: tuple[str, ...] | None = None
    base_position: str | None = None
    base_orientation: str | None = None
    rows: str = "full"

    @property
    def signals(self) -> tuple[str, ...]:
        """The signals the recomputation reads."""
        return tuple(s for s in (self.q_signal, self.base_position, self.base_orientation) if s)


#: How a figure draws a variant's several runs (seeds): one median line in a min-max band,
#: or a thin line per run.
SEEDS_MODES = ("band", "lines")
#: The default x axis label of a figure (the signals' common time base).
DEFAULT_XLABEL = "time [s]"


@dataclass(frozen=True)
class FigureSpec:
    """One figure: ``kind`` (registry), the signal drawn, labels, scale, shading, lines;
    ``description`` is its caption, ``headline`` puts it on the report's first page, ``seeds``
    says how a variant's several runs are drawn (:data:`SEEDS_MODES`)."""

    name: str
    kind: str
    signal: str
    title: str
    ylabel: str
    yscale: str
    shade: str | None
    hlines: tuple[tuple[float, str], ...]
    xlabel: str = DEFAULT_XLABEL
    description: str = ""
    headline: bool = False
    seeds: str = "band"



@dataclass(frozen=True)
class Template:
    """A validated check-in template. ``signals`` is in dependency order; ``windows`` always
    holds ``whole`` (everything) unless the template defines its own."""

    path: Path
    sha256: str
    experiment: str
    title: str
    runs: RunsSpec
    alignment: AlignmentSpec
    signals: dict[str, SignalSpec]
    windows: dict[str, WindowSpec]
    metrics: dict[str, MetricSpec]
    witnesses: WitnessSpec | None
    figures: dict[str, FigureSpec]
    summary: tuple[str, ...]
    output_root: str
    claims: tuple[ClaimSpec, ...]
    claims_file: Path | None
    doc: YamlDoc = field(repr=False, compare=False)
    description: str = ""

    @property
    def headline_figure(self) -> str | None:
        """The figure marked ``headline: true`` (at most one), or None."""
        return next((n for n, f in self.figures.items() if f.headline), None)

    @property
    def claim_scope(self) -> ClaimScope:
        """What this template's claims are checked against."""
        return ClaimScope(metrics=tuple(self.metrics), regime_keys=self.runs.regime_keys, incumbent=self.runs.incumbent)

    def run_sections(self) -> dict[str, Any]:
        """The parsed sections one run's work reads, as plain JSON data: the result cache's key.

        A run's records depend on how its identity is read from the log (``runs`` metadata
        keys), the alignment, the signals, windows, metrics and witness check, and on which
        figure draws which signal (the thinned traces): not on the template's bytes. Titles,
        descriptions, comments, claims, the summary and the output root are left out, so
        editing them reuses every cached run.
        """
        r = self.runs
        return {
            "identity": [r.metadata, r.variant_key, r.seed_key, list(r.regime_keys)],
            "alignment": _plain(self.alignment),
            "signals": {n: _plain(s, drop=("description",)) for n, s in self.signals.items()},
            "windows": {n: _plain(w) for n, w in self.windows.items()},
            "metrics": {n: _plain(m, drop=("description", "direction")) for n, m in self.metrics.items()},
            # the model's mapping, not where the template is (the orchestrator adds the URDF's hash)
            "witnesses": None if self.witnesses is None else _plain(self.witnesses, drop=("model_dir",)),
            "figures": {n: [f.signal, f.shade] for n, f in self.figures.items()},
        }

    def figure_sections(self) -> dict[str, Any]:
        """Everything the overlays are drawn from in the template (the figure cache's key)."""
        return {"figures": {n: _plain(f) for n, f in self.figures.items()}, "incumbent": self.runs.incumbent,
                "regime_keys": list(self.runs.regime_keys)}


def _plain(spec: Any, drop: tuple[str, ...] = ()) -> dict[str, Any]:
    """A frozen spec as JSON-able data (tuples as lists), without the ``drop`` fields."""
    return {k: v for k, v in asdict(spec).items() if k not in drop}


# --- sections --------------------------------------------------------------------------

_TOP = {
    "version": Field(int, required=True, help=f"the template format, {TEMPLATE_VERSION}"),
    "experiment": Field(str, required=True, check=name_check, help="names logs/logs_<date>/<experiment>/"),
    "title": Field(str),
    "description": Field(str, default="", help="what the mission and the experiment are (the report's opening words)"),
    "runs": Field(dict, required=True),
    "alignment": Field(dict, required=True),
    "signals": Field(dict, required=True),
    "windows": Field(dict),
    "metrics": Field(dict, required=True),
    "witnesses": Field(dict),
    "figures": Field(dict),
    "outputs": Field(dict),
    "claims": Field(list),
    "claims_file": Field(str),
}

_RUNS = {
    "path": Field(str, required=True, help="folder or glob of MCAP logs"),
    "glob": Field(str, default="*.mcap"),
    "metadata": Field(str, help="the MCAP metadata record naming each run's variant, seed and regime"),
    "variant_key": Field(str, default="variant"),
    "seed_key": Field(str, default="seed"),
    "regime_keys": Field(list, default=[]),
    "incumbent": Field(str, required=True, help="the variant every other is compared with"),
    "demo_campaign": Field(str),
}

_ALIGNMENT = {
    "clock": Field(str, required=True, check=printable, help="topic whose log times are the common time base"),
    "method": Field(str, default="previous", choices=ALIGN_METHODS),
    "tolerance_s": Field(float, check=tolerance_check,
                         help="one tolerance for every sampled signal (default: each its own, from its topic's rate)"),
    "time": Field(str, check=printable, help="the clock topic's stamp field (e.g. header.stamp) instead of log times"),
    "min_coverage": Field(float, default=DEFAULT_MIN_COVERAGE, check=coverage_check,
                          help="the fraction of a window's clock samples a metric needs a value at"),
}

#: The source keys of a signal: exactly one per signal (``field`` goes with ``topic``).
_SOURCES = ("topic", "diff", "norm", "versine", "column", "stack", "angle_between", "angle_from_first", "witness")
#: the unit of each recomputed witness quantity a signal can be
WITNESS_UNITS = {"p_c": "m", "s_min_J": "1", "cond_J": "1", "manipulability": "1", "reach": "m", "ee_position": "m",
                 "ee_quaternion": "", "s_min_G": "1", "cond_G": "1"}
#: keys that only a topic signal can have
_TOPIC_ONLY = ("field", "align", "tolerance_s", "hold", "names", "select", "time")
_SIGNAL = {
    "topic": Field(str, check=printable),
    "field": Field(str, check=printable),
    "diff": Field(list),
    "norm": Field(str),
    "versine": Field(str),
    "column": Field(list),
    "stack": Field(list),
    "angle_between": Field(list),
    "angle_from_first": Field(str),
    "witness": Field(str),
    "names": Field(str, check=printable),
    "select": Field((str, list)),
    "time": Field(str, check=printable),
    "unit": Field(str),
    "description": Field(str, default=""),
    "align": Field(str, choices=ALIGN_METHODS),
    "tolerance_s": Field(float, check=tolerance_check),
    "hold": Field(bool, help="true: a state, held until it changes; false: sampled within a tolerance"),
}

_WINDOW = {
    "signal": Field(str),
    "equals": Field((float, bool, str), check=lambda v: None if isinstance(v, (bool, str)) else finite(v)),
    "in": Field(list),
    "start_s": Field(float, check=finite),
    "end_s": Field(float, check=finite),
}

_METRIC = {
    "reducer": Field(str, required=True),
    "signal": Field(str, required=True),
    "window": Field(str, default=WHOLE),
    "unit": Field(str),
    "description": Field(str, default=""),
    "direction": Field(str, choices=("lower", "higher"), help="which way is better (colours the report's changes)"),
    "min_coverage": Field(float, check=coverage_check, help="this metric's coverage threshold (alignment.min_coverage)"),
}

_WITNESSES = {
    "model": Field(dict, required=True, help="the robot: {urdf, root: fixed | free_flyer, ee_frame, joints}"),
    "q": Field(str, required=True, help="signal holding the logged configuration (or the joints, with 'joints')"),
    "joints": Field(list, help="the joint name of each column of q, when q holds joints (by name) not the model's q"),
    "base": Field(dict, help="a free flyer's base pose signals {position, orientation}, with 'joints'"),
    "rows": Field(str, default="full", choices=("full", "position"), help="s_min_J of the 6 x n or the 3 x n position Jacobian"),
    "compare": Field(dict, default={}),
    "tolerance": Field((float, dict), default=1.0e-6),
    "collapse_floor": Field(float, default=0.025, check=positive),
    "window": Field(str, default=WHOLE),
}

_BASE = {"position": Field(str, required=True), "orientation": Field(str, required=True)}

_FIGURE = {
    "kind": Field(str, default="overlay", choices=FIGURE_KINDS),
    "signal": Field(str, required=True),
    "title": Field(str),
    "ylabel": Field(str),
    "yscale": Field(str, default="linear", choices=("linear", "log")),
    "shade": Field(str),
    "hlines": Field(list, default=[]),
    "xlabel": Field(str, default=DEFAULT_XLABEL),
    "description": Field(str, default="", help="the figure's caption in the report"),
    "headline": Field(bool, default=False, help="the one figure on the report's first page"),
    "seeds": Field(str, default="band", choices=SEEDS_MODES,
                   help="a variant's runs as a median line in a min-max band, or a thin line each"),
}
_HLINE = {"y": Field(float, required=True, check=finite), "label": Field(str, default="")}

_OUTPUTS = {"root": Field(str, default="logs"), "summary": Field(list)}


def _runs(doc: YamlDoc, data: Any) -> RunsSpec:
    path: Path_ = ("runs",)
    r = check_mapping(doc, path, data, _RUNS)
    keys = r["regime_keys"]
    for i, key in enumerate(keys):
        if not isinstance(key, str) or not key:
            raise fail(doc, path + ("regime_keys", i), f"expected a metadata key (a string), got {key!r}")
    if len(set(keys)) != len(keys):
        raise fail(doc, path + ("regime_keys",), "lists a key twice")
    for i, key in enumerate(keys):
        if key in RECORD_COLUMNS:
            raise fail(doc, path + ("regime_keys", i), f"'{key}' is a column of every metric record already; "
                       f"name the regime key differently (reserved: {', '.join(RECORD_COLUMNS)})")
    return RunsSpec(path=r["path"], glob=r["glob"], metadata=r["metadata"], variant_key=r["variant_key"],
                    seed_key=r["seed_key"], regime_keys=tuple(keys), incumbent=r["incumbent"],
                    demo_campaign=r["demo_campaign"])


def _alignment(doc: YamlDoc, data: Any) -> AlignmentSpec:
    a = check_mapping(doc, ("alignment",), data, _ALIGNMENT)
    return AlignmentSpec(clock=a["clock"], method=a["method"],
                         tolerance_s=None if a["tolerance_s"] is None else float(a["tolerance_s"]), time=a["time"],
                         min_coverage=float(a["min_coverage"]))


def _signal_inputs(doc: YamlDoc, path: Path_, kind: str, raw: dict[str, Any]) -> tuple[tuple[str, ...], int | None]:
    """The named inputs (and column index) of a derived signal, shape-checked."""
    value = raw[kind]
    if kind == "diff":
        if len(value) != 2 or not all(isinstance(v, str) for v in value):
            raise fail(doc, path + ("diff",), f"expected [a, b]: two signal names (a - b), got {value!r}")
        return (value[0], value[1]), None
    if kind == "column":
        ok = (len(value) == 2 and isinstance(value[0], str) and isinstance(value[1], int)
              and not isinstance(value[1], bool) and value[1] >= 0)
        if not ok:
            raise fail(doc, path + ("column",), f"expected [signal, index] with index an integer >= 0, got {value!r}")
        return (value[0],), int(value[1])
    if kind == "stack":
        if len(value) < 1 or not all(isinstance(v, str) for v in value):
            raise fail(doc, path + ("stack",), f"expected a list of signal names (the columns), got {value!r}")
        return tuple(value), None
    if kind == "angle_between":
        if len(value) != 2 or not all(isinstance(v, str) for v in value):
            raise fail(doc, path + ("angle_between",), f"expected [a, b]: two quaternion signals (x y z w), got {value!r}")
        return (value[0], value[1]), None
    if not isinstance(value, str):
        raise fail(doc, path + (kind,), f"expected a signal name, got {value!r}")
    return (value,), None


def _selection(doc: YamlDoc, path: Path_, s: dict[str, Any]) -> tuple[tuple[str, ...] | None, bool]:
    """``select`` as names and whether it was one name (a 1-D signal) or a list ((N, k))."""
    if s["names"] is None:
        if s["select"] is not None:
            raise fail(doc, path + ("select",), "'select' needs 'names' (the field holding the element names)")
        return None, False
    if s["select"] is None:
        raise fail(doc, path + ("names",), "'names' needs 'select': the element name(s) to pick, e.g. select: elbow")
    one = isinstance(s["select"], str)
    names = [s["select"]] if one else s["select"]
    if not names or not all(isinstance(n, str) and n for n in names):
        raise fail(doc, path + ("select",), f"expected a name or a list of names, got {s['select']!r}")
    if len(set(names)) != len(names):
        raise fail(doc, path + ("select",), "names a element twice")
    return tuple(names), one


def _witness_inputs(raw: Any) -> tuple[str, ...] | None:
    """The signals a ``witness`` signal is computed from: the raw ``witnesses`` section's q and
    base pose (checked when that section is parsed), None without the section."""
    if not isinstance(raw, dict):
        return None
    base = raw.get("base")
    base = base if isinstance(base, dict) else {}
    names = [raw.get("q"), base.get("position"), base.get("orientation")]
    return tuple(n for n in names if isinstance(n, str))


def _signals(doc: YamlDoc, data: Any, witness_inputs: tuple[str, ...] | None = None) -> dict[str, SignalSpec]:
    raw_all = mapping_of(doc, ("signals",), data, "signal")
    if not raw_all:
        raise fail(doc, ("signals",), "no signals defined")
    parsed: dict[str, tuple[str, dict[str, Any], tuple[str, ...], int | None]] = {}
    for name, raw in raw_all.items():
        path: Path_ = ("signals", name)
        s = check_mapping(doc, path, raw, _SIGNAL, what="a signal")
        sources = [k for k in _SOURCES if s[k] is not None]
        if len(sources) != 1:
            have = ", ".join(sources) if sources else "none"
            raise fail(doc, path, f"needs exactly one source ({', '.join(_SOURCES)}); has {have}")
        kind = sources[0]
        if kind == "topic" and s["field"] is None:
            raise fail(doc, path, "missing required key 'field' (the logged field of the topic; dotted for nested)")
        if kind != "topic":
            for key in _TOPIC_ONLY:
                if s[key] is not None:
                    raise fail(doc, path + (key,), f"'{key}' applies to topic signals only; '{name}' is derived ({kind})")
        if kind == "witness":
            if s["witness"] not in WITNESS_QUANTITIES:
                valid = ", ".join(WITNESS_QUANTITIES)
                raise fail(doc, path + ("witness",), f"unknown witness quantity '{s['witness']}'"
                           f"{suggest_name(str(s['witness']), WITNESS_QUANTITIES)}; quantities: {valid}")
            if witness_inputs is None:
                raise fail(doc, path + ("witness",), "a witness signal is recomputed with the robot's model: the "
                           "template needs a 'witnesses' section (model and q)")
            inputs, index = witness_inputs, None
        else:
            inputs, index = _signal_inputs(doc, path, kind, s) if kind != "topic" else ((), None)
        for i, dep in enumerate(inputs):
            at = path + (kind, i) if kind in ("diff", "column", "stack", "angle_between") else path + (kind,)
            ref(doc, at, dep, raw_all, "signal")
        parsed[name] = (kind, s, inputs, index)
    order = _dependency_order(doc, {n: p[2] for n, p in parsed.items()})
    out: dict[str, SignalSpec] = {}
    ndim: dict[str, int | None] = {}
    for name in order:
        kind, s, inputs, index = parsed[name]
        ndim[name] = _static_ndim(doc, name, kind, inputs, ndim)
        unit = s["unit"] if s["unit"] is not None else (
            WITNESS_UNITS[s["witness"]] if kind == "witness" else _derived_unit(kind, inputs, out))
        select, one = _selection(doc, ("signals", name), s) if kind == "topic" else (None, False)
        out[name] = SignalSpec(name=name, kind=kind, topic=s["topic"], field=s["field"], inputs=inputs, index=index,
                               unit=unit, align=s["align"],
                               tolerance_s=None if s["tolerance_s"] is None else float(s["tolerance_s"]),
                               description=s["description"], names=s["names"], select=select, select_one=one,
                               time=s["time"], witness=s["witness"], hold=s["hold"])
    return out


def _static_ndim(doc: YamlDoc, name: str, kind: str, inputs: tuple[str, ...],
                 known: Mapping[str, int | None]) -> int | None:
    """The number of dimensions of a signal where the template alone decides it (None: the log does).

    ``norm`` and ``column`` give 1-D signals; ``versine`` keeps its input's; ``diff`` its inputs'.

    Raises:
        TemplateError: a ``column`` of a signal that is 1-D by construction.
    """
    if kind == "column":
        if known[inputs[0]] == 1:
            raise fail(doc, ("signals", name, "column", 0),
                        f"column of '{inputs[0]}', which is 1-D (a norm or a column); column needs a 2-D signal")
        return 1
    if kind in ("norm", "angle_between", "angle_from_first"):
        return 1
    if kind == "witness":
        return None
    if kind == "stack":
        return 2
    if kind == "diff":
        a, b = (known[i] for i in inputs)
        return a if a is not None else b
    if kind == "versine":
        return known[inputs[0]]
    return None


#: kind -> unit of a derived signal from the specs of its inputs
_UNIT_RULES: dict[str, Callable[[tuple[SignalSpec, ...]], str]] = {
    "topic": lambda inputs: "",
    "diff": lambda inputs: inputs[0].unit,
    "norm": lambda inputs: inputs[0].unit,
    "column": lambda inputs: inputs[0].unit,
    "versine": lambda inputs: "1",
    "stack": lambda inputs: inputs[0].unit if len({i.unit for i in inputs}) == 1 else "",
    "angle_between": lambda inputs: "rad",
    "angle_from_first": lambda inputs: "rad",
    "witness": lambda inputs: "",
}


def _derived_unit(kind: str, inputs: tuple[str, ...], done: Mapping[str, SignalSpec]) -> str:
    return _UNIT_RULES[kind](tuple(done[i] for i in inputs))


def _dependency_order(doc: YamlDoc, deps: Mapping[str, tuple[str, ...]]) -> list[str]:
    """Names with inputs before users (a depth-first topological sort, declaration order kept).

    Raises:
        TemplateError: a cycle, naming it (``a -> b -> a``).
    """
    order: list[str] = []
    state: dict[str, int] = {}  # 1 visiting, 2 done

    def visit(name: str, trail: list[str]) -> None:
        if state.get(name) == 2:
            return
        if state.get(name) == 1:
            cycle = trail[trail.index(name):] + [name]
            raise fail(doc, ("signals", cycle[0]), f"signals form a cycle: {' -> '.join(cycle)}")
        state[name] = 1
        for dep in deps[name]:
            visit(dep, trail + [name])
        state[name] = 2
        order.append(name)

    for name in deps:
        visit(name, [])
    return order


def _windows(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec]) -> dict[str, WindowSpec]:
    out: dict[str, WindowSpec] = {}
    for name, raw in mapping_of(doc, ("windows",), data, "window").items():
        path: Path_ = ("windows", name)
        w = check_mapping(doc, path, raw if raw is not None else {}, _WINDOW, what="a window")
        if w["signal"] is not None:
            ref(doc, path + ("signal",), w["signal"], signals, "signal")
        else:
            for key in ("equals", "in"):
                if w[key] is not None:
                    raise fail(doc, path + (key,), f"'{key}' needs 'signal' (the signal compared with it)")
        if w["equals"] is not None and w["in"] is not None:
            raise fail(doc, path + ("in",), "give 'equals' (one value) or 'in' (a list of values), not both")
        if w["start_s"] is not None and w["end_s"] is not None and w["end_s"] <= w["start_s"]:
            raise fail(doc, path + ("end_s",), f"end_s {w['end_s']} must be after start_s {w['start_s']}")
        out[name] = WindowSpec(name=name, signal=w["signal"], equals=_window_value(w["equals"]),
                               in_=None if w["in"] is None else _window_values(doc, path + ("in",), w["in"]),
                               start_s=None if w["start_s"] is None else float(w["start_s"]),
                               end_s=None if w["end_s"] is None else float(w["end_s"]))
    out.setdefault(WHOLE, WindowSpec(name=WHOLE))
    return out


def _window_value(value: Any) -> float | str | None:
    """A window's value: strings as written, booleans and numbers as floats (True == 1.0)."""
    if value is None or isinstance(value, str):
        return value
    return float(value)


def _window_values(doc: YamlDoc, path: Path_, values: list[Any]) -> tuple[float | str, ...]:
    if not values:
        raise fail(doc, path, "expected a non-empty list of values")
    out = []
    for i, v in enumerate(values):
        if isinstance(v, (dict, list)) or v is None or (isinstance(v, float) and not math.isfinite(v)):
            raise fail(doc, path + (i,), f"expected a number or a string, got {v!r}")
        out.append(_window_value(v))
    return tuple(x for x in out if x is not None)


def _metrics(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
             windows: Mapping[str, WindowSpec], min_coverage: float = DEFAULT_MIN_COVERAGE) -> dict[str, MetricSpec]:
    out: dict[str, MetricSpec] = {}
    for name, raw in mapping_of(doc, ("metrics",), data, "metric").items():
        path: Path_ = ("metrics", name)
        if not isinstance(raw, dict):
            raise fail(doc, path, f"expected a mapping (a metric), got {type(raw).__name__}")
        if "reducer" not in raw:
            raise fail(doc, path, "missing required key 'reducer'")
        if not isinstance(raw["reducer"], str):
            raise fail(doc, path + ("reducer",), f"expected a reducer name (a string), got {raw['reducer']!r}")
        try:
            reducer = get_reducer(raw["reducer"])
        except ReducerError as err:
            raise fail(doc, path + ("reducer",), str(err)) from None
        m = check_mapping(doc, path, raw, {**_METRIC, **reducer.params}, what="a metric")
        signal = ref(doc, path + ("signal",), m["signal"], signals, "signal")
        window = ref(doc, path + ("window",), m["window"], windows, "window")
        params = {k: m[k] for k in reducer.params}
        try:
            params = check_params(reducer, params)
        except ReducerError as err:  # pragma: no cover - check_mapping already checked the same specs
            raise fail(doc, path, str(err)) from None
        unit = m["unit"] if m["unit"] is not None else reducer.unit_rule(signals[signal].unit)
        out[name] = MetricSpec(name=name, reducer=reducer.name, signal=signal, window=window, params=params,
                               unit=unit, description=m["description"], direction=m["direction"],
                               min_coverage=min_coverage if m["min_coverage"] is None else float(m["min_coverage"]))
    return out


def _witnesses(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
               windows: Mapping[str, WindowSpec]) -> WitnessSpec:
    path: Path_ = ("witnesses",)
    w = check_mapping(doc, path, data, _WITNESSES)
    q = ref(doc, path + ("q",), w["q"], signals, "signal")
    model = w["model"]
    for key in model:
        if key not in MODEL_KEYS:
            raise fail(doc, path + ("model", key), f"unknown key '{key}'{suggest_name(key, MODEL_KEYS)}; valid keys: "
                       f"{', '.join(MODEL_KEYS)}")
    for key in ("urdf", "root", "ee_frame"):
        if not isinstance(model.get(key), str) or not model[key]:
            raise fail(doc, path + ("model",), f"missing required key '{key}' (a string)")
    if model["root"] not in ("fixed", "free_flyer"):
        raise fail(doc, path + ("model", "root"), f"'{model['root']}' is not one of fixed, free_flyer")
    joints = None
    if w["joints"] is not None:
        if not w["joints"] or not all(isinstance(j, str) and j for j in w["joints"]):
            raise fail(doc, path + ("joints",), "expected a list of joint names (one per column of q)")
        joints = tuple(w["joints"])
    base = check_mapping(doc, path + ("base",), w["base"], _BASE, what="{position, orientation}") \
        if w["base"] is not None else {"position": None, "orientation": None}
    for key in ("position", "orientation"):
        if base[key] is not None:
            ref(doc, path + ("base", key), base[key], signals, "signal")
    if base["position"] is not None and joints is None:
        raise fail(doc, path + ("base",), "'base' goes with 'joints' (q then holds the joints only)")
    compare: dict[str, str] = {}
    for quantity, logged in w["compare"].items():
        ref(doc, path + ("compare", quantity), quantity, WITNESS_QUANTITIES, "witness quantity")
        if quantity in FREE_FLYER_ONLY and model["root"] != "free_flyer":
            raise fail(doc, path + ("compare", quantity), f"{quantity} is of Gamma, which only a free-flyer root has")
        compare[quantity] = ref(doc, path + ("compare", quantity), logged, signals, "signal")
    tol = w["tolerance"]
    if isinstance(tol, dict):
        tolerance: dict[str, float] = {}
        for quantity, value in tol.items():
            at = path + ("tolerance", quantity)
            ref(doc, at, quantity, tuple(compare), "compared quantity")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or positive(value):
                raise fail(doc, at, f"expected a positive number, got {value!r}")
            tolerance[quantity] = float(value)
        missing = [q_ for q_ in compare if q_ not in tolerance]
        if missing:
            raise fail(doc, path + ("tolerance",), f"no tolerance for {', '.join(missing)}")
    else:
        if positive(tol):
            raise fail(doc, path + ("tolerance",), f"must be a positive number, got {tol}")
        tolerance = {quantity: float(tol) for quantity in compare}
    window = ref(doc, path + ("window",), w["window"], windows, "window")
    return WitnessSpec(q_signal=q, compare=compare, tolerance=tolerance, collapse_floor=float(w["collapse_floor"]),
                       window=window, model=dict(model), model_dir=doc.path.parent, joints=joints,
                       base_position=base["position"], base_orientation=base["orientation"], rows=w["rows"])


def _figures(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
             windows: Mapping[str, WindowSpec]) -> dict[str, FigureSpec]:
    out: dict[str, FigureSpec] = {}
    for name, raw in mapping_of(doc, ("figures",), data, "figure").items():
        path: Path_ = ("figures", name)
        f = check_mapping(doc, path, raw, _FIGURE, what="a figure")
        signal = ref(doc, path + ("signal",), f["signal"], signals, "signal")
        shade = None if f["shade"] is None else ref(doc, path + ("shade",), f["shade"], windows, "window")
        hlines = []
        for i, h in enumerate(f["hlines"]):
            line = check_mapping(doc, path + ("hlines", i), h, _HLINE, what="a line {y, label}")
            hlines.append((float(line["y"]), line["label"]))
        if f["headline"]:
            first = next((n for n, x in out.items() if x.headline), None)
            if first is not None:
                raise fail(doc, path + ("headline",), f"figure '{first}' is the headline already; mark one figure "
                           "headline: true")
        out[name] = FigureSpec(name=name, kind=f["kind"], signal=signal, title=f["title"] or name,
                               ylabel=f["ylabel"] if f["ylabel"] is not None else signals[signal].unit,
                               yscale=f["yscale"], shade=shade, hlines=tuple(hlines), xlabel=f["xlabel"],
                               description=f["description"], headline=f["headline"], seeds=f["seeds"])
    return out


def _outputs(doc: YamlDoc, data: Any, metrics: Mapping[str, MetricSpec]) -> tuple[str, tuple[str, ...]]:
    o = check_mapping(doc, ("outputs",), data if data is not None else {}, _OUTPUTS)
    if o["summary"] is None:
        return o["root"], tuple(metrics)
    summary = tuple(ref(doc, ("outputs", "summary", i), m, metrics, "metric") for i, m in enumerate(o["summary"]))
    return o["root"], summary


# --- entry points ----------------------------------------------------------------------

def load_template(path: str | Path, *, claims_file: str | Path | None = None) -> Template:
    """Read and validate a check-in template (and the claims file it names).

    Args:
        path: the template YAML.
        claims_file: where the claims file the template names really is, overriding the
            template's ``claims_file`` (for the copies in a check-in folder, where it is
            ``claims.yaml`` whatever the template called it). Ignored when the template has
            no ``claims_file``.

    Returns:
        The :class:`Template`; its ``claims`` are the inline ones or those of ``claims_file``
        (resolved relative to the template's folder).

    Raises:
        TemplateError: the file cannot be read or anything in it is invalid; the message
            names the file, the line, the key path and the nearest valid name.
    """
    path = Path(path)
    try:
        doc = load_yaml(path)
    except YamlError as err:
        raise TemplateError(one_line(str(err))) from None
    top = check_mapping(doc, (), doc.data, _TOP, what="a check-in template")
    if top["version"] != TEMPLATE_VERSION:
        raise fail(doc, ("version",), f"unsupported template version {top['version']}; this tool reads version {TEMPLATE_VERSION}")
    runs = _runs(doc, top["runs"])
    alignment = _alignment(doc, top["alignment"])
    signals = _signals(doc, top["signals"], _witness_inputs(top["witnesses"]))
    windows = _windows(doc, top["windows"], signals)
    metrics = _metrics(doc, top["metrics"], signals, windows, alignment.min_coverage)
    witnesses = None if top["witnesses"] is None else _witnesses(doc, top["witnesses"], signals, windows)
    figures = _figures(doc, top["figures"], signals, windows)
    root, summary = _outputs(doc, top["outputs"], metrics)
    if top["claims"] is not None and top["claims_file"] is not None:
        raise fail(doc, ("claims_file",), "give claims inline ('claims') or in a file ('claims_file'), not both")
    if top["claims_file"] is None:
        claims_file = None
    else:
        claims_file = Path(claims_file) if claims_file is not None else path.parent / top["claims_file"]
    template = Template(path=path, sha256=sha256_file(path), experiment=top["experiment"],
                        title=top["title"] or top["experiment"], runs=runs, alignment=alignment, signals=signals,
                        windows=windows, metrics=metrics, witnesses=witnesses, figures=figures, summary=summary,
                        output_root=root, claims=(), claims_file=claims_file, doc=doc,
                        description=top["description"])
    if top["claims"] is not None:
        claims = parse_claims(doc, ("claims",), top["claims"], template.claim_scope)
    elif claims_file is not None:
        if not claims_file.is_file():
            hint = " (relative to the template's folder)" if claims_file.parent == path.parent else ""
            raise fail(doc, ("claims_file",), f"claims file {claims_file} not found{hint}")
        claims = load_claims(claims_file, template.claim_scope)
    else:
        claims = ()
    return replace(template, claims=claims)


