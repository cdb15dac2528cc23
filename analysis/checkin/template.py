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
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.checkin.reducers import ReducerError, check_params, get_reducer
from analysis.provenance import sha256_file
from analysis.yamlio import Field, Path_, YamlDoc, YamlError, check_fields, load_yaml, suggest

#: The template format this code reads.
TEMPLATE_VERSION = 1
#: Alignment methods (see analysis.checkin.signals.align).
ALIGN_METHODS = ("previous", "nearest", "linear")
#: Figure kinds; keep in step with analysis.checkin.figures.FIGURE_KINDS (not imported here so
#: reading a template does not import matplotlib).
FIGURE_KINDS = ("overlay",)
#: Quantities the witness check recomputes from q (analysis.robot batch_witnesses).
WITNESS_QUANTITIES = ("p_c", "s_min_J", "s_min_G", "cond_J", "cond_G", "reach")
#: Claim gate operators and improvement directions.
GATE_OPS = ("<=", "<", ">=", ">")
DIRECTIONS = ("lower", "higher")
#: The window every metric uses unless it names another; defined implicitly when absent.
WHOLE = "whole"

_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class TemplateError(YamlError):
    """A check-in template (or claims file) that cannot be used as written."""


# --- the parsed template ---------------------------------------------------------------

@dataclass(frozen=True)
class RunsSpec:
    """Where the logs are and how their metadata names variant, seed and regime."""

    path: str
    glob: str
    metadata: str
    variant_key: str
    seed_key: str
    regime_keys: tuple[str, ...]
    incumbent: str
    demo_campaign: str | None


@dataclass(frozen=True)
class AlignmentSpec:
    """The common time base: the clock topic's log times, the default method and tolerance."""

    clock: str
    method: str
    tolerance_s: float


@dataclass(frozen=True)
class SignalSpec:
    """One signal: a logged field (``kind == "topic"``) or derived from other signals.

    ``kind`` is one of ``topic``, ``diff`` (inputs a, b: a - b), ``norm`` (Euclidean norm over
    the last axis), ``versine`` (1 - cos), ``column`` (column ``index`` of a 2-D signal).
    ``unit`` is resolved (a derived signal's from its inputs unless given). ``align`` and
    ``tolerance_s`` are per-signal overrides of the alignment (topic signals only; None: the
    template's).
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


@dataclass(frozen=True)
class WindowSpec:
    """Clock samples where ``signal == equals`` (or, without ``equals``, where the signal is
    true / non-zero) and ``start_s <= t_s < end_s``; unset parts do not restrict."""

    name: str
    signal: str | None = None
    equals: float | None = None
    start_s: float | None = None
    end_s: float | None = None


@dataclass(frozen=True)
class MetricSpec:
    """One number per run: ``reducer`` over ``signal`` in ``window`` with ``params``.

    ``unit`` is the override from the template or the reducer's unit rule applied to the
    signal's unit.
    """

    name: str
    reducer: str
    signal: str
    window: str
    params: dict[str, Any]
    unit: str
    description: str = ""


@dataclass(frozen=True)
class WitnessSpec:
    """Recompute witnesses from the logged configuration and compare with the logged ones."""

    q_signal: str
    compare: dict[str, str]
    tolerance: dict[str, float]
    collapse_floor: float
    window: str


@dataclass(frozen=True)
class FigureSpec:
    """One figure: ``kind`` (registry), the signal drawn, labels, scale, shading, lines."""

    name: str
    kind: str
    signal: str
    title: str
    ylabel: str
    yscale: str
    shade: str | None
    hlines: tuple[tuple[float, str], ...]


@dataclass(frozen=True)
class Improve:
    """A claimed improvement of ``metric`` in ``direction`` (``lower`` | ``higher``)."""

    metric: str
    direction: str


@dataclass(frozen=True)
class Gate:
    """``candidate metric <op> value`` or ``candidate metric <op> relative * incumbent metric``."""

    metric: str
    op: str
    value: float | None
    relative: float | None


@dataclass(frozen=True)
class Evidence:
    """How much evidence a verdict needs."""

    min_samples: int = 1000
    confidence: float = 0.95
    bootstrap: int = 2000


@dataclass(frozen=True)
class ClaimSpec:
    """A claim that ``candidate`` beats ``incumbent`` in ``regime``; regime values are strings
    (YAML 1.1 ``on``/``off`` booleans come back as ``"on"``/``"off"``)."""

    id: str
    candidate: str
    incumbent: str
    regime: dict[str, str]
    improves: tuple[Improve, ...]
    gates: tuple[Gate, ...]
    evidence: Evidence
    description: str = ""
    line: int | None = None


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


# --- small checks ----------------------------------------------------------------------

def _name_check(value: Any) -> str | None:
    return None if _NAME.match(str(value)) else f"'{value}' must match [A-Za-z0-9_-]+ (it names a folder)"


def _printable(value: Any) -> str | None:
    return None if str(value).isprintable() and str(value).strip() else f"'{_one_line(str(value))}' must be a non-empty name without control characters"


def _positive(value: Any) -> str | None:
    return None if value > 0 and math.isfinite(value) else f"must be a positive number, got {value}"


def _non_negative(value: Any) -> str | None:
    return None if value >= 0 and math.isfinite(value) else f"must be a finite number >= 0, got {value}"


#: Longest alignment tolerance: log times are int64 nanoseconds (9.2e9 s in all).
MAX_TOLERANCE_S = 1e9
#: Most bootstrap resamples a claim may ask for (each is a row of indices per run).
MAX_BOOTSTRAP = 100_000


def _tolerance(value: Any) -> str | None:
    if not (value >= 0 and math.isfinite(value)):
        return f"must be a finite number >= 0, got {value}"
    return None if value <= MAX_TOLERANCE_S else f"must be at most {MAX_TOLERANCE_S:g} s (log times are int64 nanoseconds), got {value:g}"


def _finite(value: Any) -> str | None:
    return None if math.isfinite(value) else f"must be a finite number, got {value}"


def _one_line(text: str) -> str:
    """Control characters from the YAML (a name holding a newline) shown escaped: one line always."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def _fail(doc: YamlDoc, path: Path_, message: str) -> TemplateError:
    """A :class:`TemplateError` in the ``file:line: key.path: message`` form, on one line."""
    return TemplateError(_one_line(str(doc.error(path, message))))


def _fields(doc: YamlDoc, path: Path_, data: Any, fields: Mapping[str, Field], what: str = "") -> dict[str, Any]:
    try:
        return check_fields(doc, path, data, fields, what=what)
    except TemplateError:
        raise
    except YamlError as err:
        raise TemplateError(_one_line(str(err))) from None


def _ref(doc: YamlDoc, path: Path_, name: Any, known: Mapping[str, Any] | tuple[str, ...], what: str) -> str:
    """``name`` if it is one of ``known``, else an error suggesting the nearest."""
    if not isinstance(name, str):
        raise _fail(doc, path, f"expected the name of a {what} (a string), got {name!r}")
    if name not in known:
        valid = ", ".join(known) or "none defined"
        raise _fail(doc, path, f"unknown {what} '{name}'{suggest(name, known)}; {what}s: {valid}")
    return name


def _mapping_of(doc: YamlDoc, path: Path_, data: Any, what: str) -> dict[str, Any]:
    """A mapping of names to entries (``signals``, ``metrics``, ...); names must be identifiers."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise _fail(doc, path, f"expected a mapping of {what} names to {what}s, got {type(data).__name__}")
    for name in data:
        if not isinstance(name, str) or not _IDENT.match(name):
            raise _fail(doc, path + (name,), f"{what} name '{name}' must be an identifier ([A-Za-z_][A-Za-z0-9_]*)")
    return data


def _regime_value(value: Any) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


# --- sections --------------------------------------------------------------------------

_TOP = {
    "version": Field(int, required=True, help=f"the template format, {TEMPLATE_VERSION}"),
    "experiment": Field(str, required=True, check=_name_check, help="names logs/logs_<date>/<experiment>/"),
    "title": Field(str),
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
    "metadata": Field(str, default="breve_run"),
    "variant_key": Field(str, default="variant"),
    "seed_key": Field(str, default="seed"),
    "regime_keys": Field(list, default=["targeting"]),
    "incumbent": Field(str, required=True, help="the variant every other is compared with"),
    "demo_campaign": Field(str),
}

_ALIGNMENT = {
    "clock": Field(str, required=True, check=_printable, help="topic whose log times are the common time base"),
    "method": Field(str, default="previous", choices=ALIGN_METHODS),
    "tolerance_s": Field(float, required=True, check=_tolerance,
                         help="a source sample further than this from the clock time gives NaN"),
}

#: The source keys of a signal: exactly one per signal (``field`` goes with ``topic``).
_SOURCES = ("topic", "diff", "norm", "versine", "column")
_SIGNAL = {
    "topic": Field(str, check=_printable),
    "field": Field(str, check=_printable),
    "diff": Field(list),
    "norm": Field(str),
    "versine": Field(str),
    "column": Field(list),
    "unit": Field(str),
    "description": Field(str, default=""),
    "align": Field(str, choices=ALIGN_METHODS),
    "tolerance_s": Field(float, check=_tolerance),
}

_WINDOW = {
    "signal": Field(str),
    "equals": Field((float, bool), check=lambda v: None if isinstance(v, bool) else _finite(v)),
    "start_s": Field(float, check=_finite),
    "end_s": Field(float, check=_finite),
}

_METRIC = {
    "reducer": Field(str, required=True),
    "signal": Field(str, required=True),
    "window": Field(str, default=WHOLE),
    "unit": Field(str),
    "description": Field(str, default=""),
}

_WITNESSES = {
    "q": Field(str, required=True, help="signal holding the logged configuration (N, 14)"),
    "compare": Field(dict, default={}),
    "tolerance": Field((float, dict), default=1.0e-6),
    "collapse_floor": Field(float, default=0.025, check=_positive),
    "window": Field(str, default=WHOLE),
}

_FIGURE = {
    "kind": Field(str, default="overlay", choices=FIGURE_KINDS),
    "signal": Field(str, required=True),
    "title": Field(str),
    "ylabel": Field(str),
    "yscale": Field(str, default="linear", choices=("linear", "log")),
    "shade": Field(str),
    "hlines": Field(list, default=[]),
}
_HLINE = {"y": Field(float, required=True, check=_finite), "label": Field(str, default="")}

_OUTPUTS = {"root": Field(str, default="logs"), "summary": Field(list)}

_CLAIM = {
    "id": Field(str, required=True, check=_name_check),
    "candidate": Field(str, required=True, help="the variant the claim is about"),
    "incumbent": Field(str),
    "regime": Field(dict, required=True, help="the regime it will fly in, e.g. {targeting: on}"),
    "improves": Field(list, default=[]),
    "gates": Field(list, default=[]),
    "evidence": Field(dict, default={}),
    "description": Field(str, default=""),
}
_IMPROVE = {"metric": Field(str, required=True), "direction": Field(str, required=True, choices=DIRECTIONS)}
_GATE = {
    "metric": Field(str, required=True),
    "op": Field(str, required=True, choices=GATE_OPS),
    "value": Field(float, check=_finite),
    "relative": Field(float, check=_positive),
}
_EVIDENCE = {
    "min_samples": Field(int, default=Evidence.min_samples, check=lambda v: None if v >= 1 else "must be >= 1"),
    "confidence": Field(float, default=Evidence.confidence,
                        check=lambda v: None if 0 < v < 1 else f"must be between 0 and 1 (exclusive), got {v}"),
    "bootstrap": Field(int, default=Evidence.bootstrap,
                       check=lambda v: None if 1 <= v <= MAX_BOOTSTRAP else f"must be between 1 and {MAX_BOOTSTRAP}, got {v}"),
}


def _runs(doc: YamlDoc, data: Any) -> RunsSpec:
    path: Path_ = ("runs",)
    r = _fields(doc, path, data, _RUNS)
    keys = r["regime_keys"]
    for i, key in enumerate(keys):
        if not isinstance(key, str) or not key:
            raise _fail(doc, path + ("regime_keys", i), f"expected a metadata key (a string), got {key!r}")
    if len(set(keys)) != len(keys):
        raise _fail(doc, path + ("regime_keys",), "lists a key twice")
    return RunsSpec(path=r["path"], glob=r["glob"], metadata=r["metadata"], variant_key=r["variant_key"],
                    seed_key=r["seed_key"], regime_keys=tuple(keys), incumbent=r["incumbent"],
                    demo_campaign=r["demo_campaign"])


def _alignment(doc: YamlDoc, data: Any) -> AlignmentSpec:
    a = _fields(doc, ("alignment",), data, _ALIGNMENT)
    return AlignmentSpec(clock=a["clock"], method=a["method"], tolerance_s=float(a["tolerance_s"]))


def _signal_inputs(doc: YamlDoc, path: Path_, kind: str, raw: dict[str, Any]) -> tuple[tuple[str, ...], int | None]:
    """The named inputs (and column index) of a derived signal, shape-checked."""
    value = raw[kind]
    if kind == "diff":
        if len(value) != 2 or not all(isinstance(v, str) for v in value):
            raise _fail(doc, path + ("diff",), f"expected [a, b]: two signal names (a - b), got {value!r}")
        return (value[0], value[1]), None
    if kind == "column":
        ok = (len(value) == 2 and isinstance(value[0], str) and isinstance(value[1], int)
              and not isinstance(value[1], bool) and value[1] >= 0)
        if not ok:
            raise _fail(doc, path + ("column",), f"expected [signal, index] with index an integer >= 0, got {value!r}")
        return (value[0],), int(value[1])
    return (value,), None


def _signals(doc: YamlDoc, data: Any) -> dict[str, SignalSpec]:
    raw_all = _mapping_of(doc, ("signals",), data, "signal")
    if not raw_all:
        raise _fail(doc, ("signals",), "no signals defined")
    parsed: dict[str, tuple[str, dict[str, Any], tuple[str, ...], int | None]] = {}
    for name, raw in raw_all.items():
        path: Path_ = ("signals", name)
        s = _fields(doc, path, raw, _SIGNAL, what="a signal")
        sources = [k for k in _SOURCES if s[k] is not None]
        if len(sources) != 1:
            have = ", ".join(sources) if sources else "none"
            raise _fail(doc, path, f"needs exactly one source ({', '.join(_SOURCES)}); has {have}")
        kind = sources[0]
        if kind == "topic" and s["field"] is None:
            raise _fail(doc, path, "missing required key 'field' (the logged field of the topic; dotted for nested)")
        if kind != "topic":
            for key in ("field", "align", "tolerance_s"):
                if s[key] is not None:
                    raise _fail(doc, path + (key,), f"'{key}' applies to topic signals only; '{name}' is derived ({kind})")
        inputs, index = _signal_inputs(doc, path, kind, s) if kind != "topic" else ((), None)
        for i, dep in enumerate(inputs):
            at = path + (kind, i) if kind in ("diff", "column") else path + (kind,)
            _ref(doc, at, dep, raw_all, "signal")
        parsed[name] = (kind, s, inputs, index)
    order = _dependency_order(doc, {n: p[2] for n, p in parsed.items()})
    out: dict[str, SignalSpec] = {}
    ndim: dict[str, int | None] = {}
    for name in order:
        kind, s, inputs, index = parsed[name]
        ndim[name] = _static_ndim(doc, name, kind, inputs, ndim)
        unit = s["unit"] if s["unit"] is not None else _derived_unit(kind, inputs, out)
        out[name] = SignalSpec(name=name, kind=kind, topic=s["topic"], field=s["field"], inputs=inputs, index=index,
                               unit=unit, align=s["align"],
                               tolerance_s=None if s["tolerance_s"] is None else float(s["tolerance_s"]),
                               description=s["description"])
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
            raise _fail(doc, ("signals", name, "column", 0),
                        f"column of '{inputs[0]}', which is 1-D (a norm or a column); column needs a 2-D signal")
        return 1
    if kind == "norm":
        return 1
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
            raise _fail(doc, ("signals", cycle[0]), f"signals form a cycle: {' -> '.join(cycle)}")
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
    for name, raw in _mapping_of(doc, ("windows",), data, "window").items():
        path: Path_ = ("windows", name)
        w = _fields(doc, path, raw if raw is not None else {}, _WINDOW, what="a window")
        if w["signal"] is not None:
            _ref(doc, path + ("signal",), w["signal"], signals, "signal")
        elif w["equals"] is not None:
            raise _fail(doc, path + ("equals",), "'equals' needs 'signal' (the signal compared with it)")
        if w["start_s"] is not None and w["end_s"] is not None and w["end_s"] <= w["start_s"]:
            raise _fail(doc, path + ("end_s",), f"end_s {w['end_s']} must be after start_s {w['start_s']}")
        equals = None if w["equals"] is None else float(w["equals"])
        out[name] = WindowSpec(name=name, signal=w["signal"], equals=equals,
                               start_s=None if w["start_s"] is None else float(w["start_s"]),
                               end_s=None if w["end_s"] is None else float(w["end_s"]))
    out.setdefault(WHOLE, WindowSpec(name=WHOLE))
    return out


def _metrics(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
             windows: Mapping[str, WindowSpec]) -> dict[str, MetricSpec]:
    out: dict[str, MetricSpec] = {}
    for name, raw in _mapping_of(doc, ("metrics",), data, "metric").items():
        path: Path_ = ("metrics", name)
        if not isinstance(raw, dict):
            raise _fail(doc, path, f"expected a mapping (a metric), got {type(raw).__name__}")
        if "reducer" not in raw:
            raise _fail(doc, path, "missing required key 'reducer'")
        if not isinstance(raw["reducer"], str):
            raise _fail(doc, path + ("reducer",), f"expected a reducer name (a string), got {raw['reducer']!r}")
        try:
            reducer = get_reducer(raw["reducer"])
        except ReducerError as err:
            raise _fail(doc, path + ("reducer",), str(err)) from None
        m = _fields(doc, path, raw, {**_METRIC, **reducer.params}, what="a metric")
        signal = _ref(doc, path + ("signal",), m["signal"], signals, "signal")
        window = _ref(doc, path + ("window",), m["window"], windows, "window")
        params = {k: m[k] for k in reducer.params}
        try:
            params = check_params(reducer, params)
        except ReducerError as err:  # pragma: no cover - _fields already checked the same specs
            raise _fail(doc, path, str(err)) from None
        unit = m["unit"] if m["unit"] is not None else reducer.unit_rule(signals[signal].unit)
        out[name] = MetricSpec(name=name, reducer=reducer.name, signal=signal, window=window, params=params,
                               unit=unit, description=m["description"])
    return out


def _witnesses(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
               windows: Mapping[str, WindowSpec]) -> WitnessSpec:
    path: Path_ = ("witnesses",)
    w = _fields(doc, path, data, _WITNESSES)
    q = _ref(doc, path + ("q",), w["q"], signals, "signal")
    compare: dict[str, str] = {}
    for quantity, logged in w["compare"].items():
        _ref(doc, path + ("compare", quantity), quantity, WITNESS_QUANTITIES, "witness quantity")
        compare[quantity] = _ref(doc, path + ("compare", quantity), logged, signals, "signal")
    tol = w["tolerance"]
    if isinstance(tol, dict):
        tolerance: dict[str, float] = {}
        for quantity, value in tol.items():
            at = path + ("tolerance", quantity)
            _ref(doc, at, quantity, tuple(compare), "compared quantity")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or _positive(value):
                raise _fail(doc, at, f"expected a positive number, got {value!r}")
            tolerance[quantity] = float(value)
        missing = [q_ for q_ in compare if q_ not in tolerance]
        if missing:
            raise _fail(doc, path + ("tolerance",), f"no tolerance for {', '.join(missing)}")
    else:
        if _positive(tol):
            raise _fail(doc, path + ("tolerance",), f"must be a positive number, got {tol}")
        tolerance = {quantity: float(tol) for quantity in compare}
    window = _ref(doc, path + ("window",), w["window"], windows, "window")
    return WitnessSpec(q_signal=q, compare=compare, tolerance=tolerance,
                       collapse_floor=float(w["collapse_floor"]), window=window)


def _figures(doc: YamlDoc, data: Any, signals: Mapping[str, SignalSpec],
             windows: Mapping[str, WindowSpec]) -> dict[str, FigureSpec]:
    out: dict[str, FigureSpec] = {}
    for name, raw in _mapping_of(doc, ("figures",), data, "figure").items():
        path: Path_ = ("figures", name)
        f = _fields(doc, path, raw, _FIGURE, what="a figure")
        signal = _ref(doc, path + ("signal",), f["signal"], signals, "signal")
        shade = None if f["shade"] is None else _ref(doc, path + ("shade",), f["shade"], windows, "window")
        hlines = []
        for i, h in enumerate(f["hlines"]):
            line = _fields(doc, path + ("hlines", i), h, _HLINE, what="a line {y, label}")
            hlines.append((float(line["y"]), line["label"]))
        out[name] = FigureSpec(name=name, kind=f["kind"], signal=signal, title=f["title"] or name,
                               ylabel=f["ylabel"] if f["ylabel"] is not None else signals[signal].unit,
                               yscale=f["yscale"], shade=shade, hlines=tuple(hlines))
    return out


def _outputs(doc: YamlDoc, data: Any, metrics: Mapping[str, MetricSpec]) -> tuple[str, tuple[str, ...]]:
    o = _fields(doc, ("outputs",), data if data is not None else {}, _OUTPUTS)
    if o["summary"] is None:
        return o["root"], tuple(metrics)
    summary = tuple(_ref(doc, ("outputs", "summary", i), m, metrics, "metric") for i, m in enumerate(o["summary"]))
    return o["root"], summary


def parse_claims(doc: YamlDoc, path: Path_, data: Any, metrics: Mapping[str, Any], runs: RunsSpec) -> tuple[ClaimSpec, ...]:
    """Claims at ``path`` of ``doc`` (a list), checked against ``metrics`` and ``runs``.

    Raises:
        TemplateError: a bad claim (see :func:`load_template`).
    """
    if not isinstance(data, list):
        raise _fail(doc, path, f"expected a list of claims, got {type(data).__name__}")
    out: list[ClaimSpec] = []
    seen: set[str] = set()
    for i, raw in enumerate(data):
        at: Path_ = path + (i,)
        c = _fields(doc, at, raw, _CLAIM, what="a claim")
        if c["id"] in seen:
            raise _fail(doc, at + ("id",), f"claim id '{c['id']}' is used twice")
        seen.add(c["id"])
        incumbent = c["incumbent"] if c["incumbent"] is not None else runs.incumbent
        if c["candidate"] == incumbent:
            raise _fail(doc, at + ("candidate",), f"candidate '{c['candidate']}' is the incumbent; a claim compares two variants")
        regime: dict[str, str] = {}
        for key, value in c["regime"].items():
            _ref(doc, at + ("regime", key), str(key), runs.regime_keys, "regime key")
            if isinstance(value, (dict, list)) or value is None:
                raise _fail(doc, at + ("regime", key), f"expected a value (e.g. on), got {value!r}")
            regime[str(key)] = _regime_value(value)
        improves = tuple(_improve(doc, at + ("improves", j), raw_i, metrics) for j, raw_i in enumerate(c["improves"]))
        gates = tuple(_gate(doc, at + ("gates", j), raw_g, metrics) for j, raw_g in enumerate(c["gates"]))
        if not improves and not gates:
            raise _fail(doc, at, "a claim needs at least one entry under 'improves' or 'gates'")
        e = _fields(doc, at + ("evidence",), c["evidence"], _EVIDENCE, what="evidence")
        evidence = Evidence(min_samples=e["min_samples"], confidence=float(e["confidence"]), bootstrap=e["bootstrap"])
        out.append(ClaimSpec(id=c["id"], candidate=c["candidate"], incumbent=incumbent, regime=regime,
                             improves=improves, gates=gates, evidence=evidence, description=c["description"],
                             line=doc.line(at)))
    return tuple(out)


def _improve(doc: YamlDoc, path: Path_, raw: Any, metrics: Mapping[str, Any]) -> Improve:
    i = _fields(doc, path, raw, _IMPROVE, what="{metric, direction}")
    return Improve(metric=_ref(doc, path + ("metric",), i["metric"], metrics, "metric"), direction=i["direction"])


def _gate(doc: YamlDoc, path: Path_, raw: Any, metrics: Mapping[str, Any]) -> Gate:
    g = _fields(doc, path, raw, _GATE, what="{metric, op, value | relative}")
    metric = _ref(doc, path + ("metric",), g["metric"], metrics, "metric")
    if (g["value"] is None) == (g["relative"] is None):
        have = "both" if g["value"] is not None else "neither"
        raise _fail(doc, path, f"a gate needs exactly one of 'value' (absolute) or 'relative' (factor on the incumbent); has {have}")
    return Gate(metric=metric, op=g["op"], value=None if g["value"] is None else float(g["value"]),
                relative=None if g["relative"] is None else float(g["relative"]))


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
        raise TemplateError(_one_line(str(err))) from None
    top = _fields(doc, (), doc.data, _TOP, what="a check-in template")
    if top["version"] != TEMPLATE_VERSION:
        raise _fail(doc, ("version",), f"unsupported template version {top['version']}; this tool reads version {TEMPLATE_VERSION}")
    runs = _runs(doc, top["runs"])
    alignment = _alignment(doc, top["alignment"])
    signals = _signals(doc, top["signals"])
    windows = _windows(doc, top["windows"], signals)
    metrics = _metrics(doc, top["metrics"], signals, windows)
    witnesses = None if top["witnesses"] is None else _witnesses(doc, top["witnesses"], signals, windows)
    figures = _figures(doc, top["figures"], signals, windows)
    root, summary = _outputs(doc, top["outputs"], metrics)
    if top["claims"] is not None and top["claims_file"] is not None:
        raise _fail(doc, ("claims_file",), "give claims inline ('claims') or in a file ('claims_file'), not both")
    if top["claims_file"] is None:
        claims_file = None
    else:
        claims_file = Path(claims_file) if claims_file is not None else path.parent / top["claims_file"]
    template = Template(path=path, sha256=sha256_file(path), experiment=top["experiment"],
                        title=top["title"] or top["experiment"], runs=runs, alignment=alignment, signals=signals,
                        windows=windows, metrics=metrics, witnesses=witnesses, figures=figures, summary=summary,
                        output_root=root, claims=(), claims_file=claims_file, doc=doc)
    if top["claims"] is not None:
        claims = parse_claims(doc, ("claims",), top["claims"], metrics, runs)
    elif claims_file is not None:
        if not claims_file.is_file():
            hint = " (relative to the template's folder)" if claims_file.parent == path.parent else ""
            raise _fail(doc, ("claims_file",), f"claims file {claims_file} not found{hint}")
        claims = load_claims(claims_file, template)
    else:
        claims = ()
    return _replace_claims(template, claims)


def _replace_claims(template: Template, claims: tuple[ClaimSpec, ...]) -> Template:
    from dataclasses import replace

    return replace(template, claims=claims)


_CLAIMS_FILE = {"version": Field(int), "claims": Field(list, required=True)}


def load_claims(path: str | Path, template: Template) -> tuple[ClaimSpec, ...]:
    """Read a claims file (a list of claims, or a mapping with ``claims:`` and an optional
    ``version: 1``) and validate it against ``template``'s metrics and regime keys.

    Raises:
        TemplateError: the file cannot be read or a claim is invalid (file:line: key path).
    """
    try:
        doc = load_yaml(path)
    except YamlError as err:
        raise TemplateError(_one_line(str(err))) from None
    if isinstance(doc.data, list):
        return parse_claims(doc, (), doc.data, template.metrics, template.runs)
    top = _fields(doc, (), doc.data, _CLAIMS_FILE, what="a claims file")
    if top["version"] is not None and top["version"] != TEMPLATE_VERSION:
        raise _fail(doc, ("version",), f"unsupported claims file version {top['version']}; this tool reads version {TEMPLATE_VERSION}")
    return parse_claims(doc, ("claims",), top["claims"], template.metrics, template.runs)
