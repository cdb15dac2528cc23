"""The claims schema: what a claim says, validated against the template's metrics and regimes.

A claim (docs/template.md, "Claims") names a candidate variant, the incumbent, the regime it
will fly in, the metrics it claims to improve and the gates that must hold. Claims are written
inline in the template (``claims:``) or in a file the template names (``claims_file:``); both
are read here. Adjudication (:mod:`analysis.adjudication`) uses the parsed :class:`ClaimSpec`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.schema.common import TemplateError, check_mapping, fail, finite, name_check, one_line, positive, ref, regime_value
from analysis.yamlio import Field, Path_, YamlDoc, YamlError, dotted, load_yaml

#: The claims file format this code reads (the same number as the template's).
CLAIMS_VERSION = 1
#: Claim gate operators and improvement directions.
GATE_OPS = ("<=", "<", ">=", ">")
DIRECTIONS = ("lower", "higher")
#: Runs per side a claim needs before it can be accepted (``evidence.min_runs``): three is the
#: fewest whose spread a t-interval can use with any power (two leave one degree of freedom:
#: t = 12.7 at 95 %), and one run each says nothing about the run-to-run spread.
DEFAULT_MIN_RUNS = 3
#: The smallest improvement a claim counts (``min_effect``) when it names none: 5 % of the
#: incumbent's value. The same 5 % is the history's minimum step (docs/architecture.md, "The
#: step rule"), so a change too small to be a step between nights is not an improvement either;
#: at the demo's seed spread (paired differences 0.2-6 % of the level) five seeds detect twice
#: it with >= 80 % power (docs/calibration.md).
DEFAULT_MIN_EFFECT = "5%"
_PERCENT_RE = re.compile(r"^\s*(?P<number>[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*%\s*$")


@dataclass(frozen=True)
class ClaimScope:
    """What claims are checked against: the template's metric names, regime keys and incumbent."""

    metrics: tuple[str, ...]
    regime_keys: tuple[str, ...]
    incumbent: str


@dataclass(frozen=True)
class MinEffect:
    """The smallest improvement that counts: ``value`` in the metric's unit, or (``relative``)
    that fraction of the incumbent's value. ``text`` is how the template wrote it (``5%``,
    ``0.002``); ``at`` is where (``file:line: key.path``), for an error about it later (a
    percentage of an incumbent that is 0)."""

    value: float
    relative: bool
    text: str
    at: str = field(default="", compare=False)

    def threshold(self, incumbent: float) -> float:
        """The minimum effect in the metric's unit, against the incumbent's value."""
        return self.value * abs(incumbent) if self.relative else self.value


def _default_min_effect() -> MinEffect:
    return MinEffect(float(DEFAULT_MIN_EFFECT.rstrip("%")) / 100.0, True, DEFAULT_MIN_EFFECT, "")


@dataclass(frozen=True)
class Improve:
    """A claimed improvement of ``metric`` in ``direction`` (``lower`` | ``higher``), which
    counts only when it is larger than ``min_effect``."""

    metric: str
    direction: str
    min_effect: MinEffect = field(default_factory=_default_min_effect)


@dataclass(frozen=True)
class Gate:
    """``candidate metric <op> value`` or ``candidate metric <op> relative * incumbent metric``."""

    metric: str
    op: str
    value: float | None
    relative: float | None


@dataclass(frozen=True)
class Evidence:
    """How much evidence a verdict needs: samples per metric record, runs per side, the
    confidence of the intervals, and the claim's default minimum effect."""

    min_samples: int = 1000
    confidence: float = 0.95
    min_runs: int = DEFAULT_MIN_RUNS
    min_effect: MinEffect = field(default_factory=_default_min_effect)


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


_CLAIM = {
    "id": Field(str, required=True, check=name_check),
    "candidate": Field(str, required=True, help="the variant the claim is about"),
    "incumbent": Field(str),
    "regime": Field(dict, help="the regime it will fly in: a value per regime key of the template"),
    "improves": Field(list, default=[]),
    "gates": Field(list, default=[]),
    "evidence": Field(dict, default={}),
    "description": Field(str, default=""),
}
_IMPROVE = {"metric": Field(str, required=True), "direction": Field(str, required=True, choices=DIRECTIONS),
            "min_effect": Field(help="the smallest improvement that counts: 5% (of the incumbent) or 0.002 (the metric's unit)")}
_GATE = {
    "metric": Field(str, required=True),
    "op": Field(str, required=True, choices=GATE_OPS),
    "value": Field(float, check=finite),
    "relative": Field(float, check=positive),
}
_EVIDENCE = {
    "min_samples": Field(int, default=Evidence.min_samples, check=lambda v: None if v >= 1 else "must be >= 1"),
    "confidence": Field(float, default=Evidence.confidence,
                        check=lambda v: None if 0 < v < 1 else f"must be between 0 and 1 (exclusive), got {v}"),
    "min_runs": Field(int, default=DEFAULT_MIN_RUNS, check=lambda v: None if v >= 1 else f"must be >= 1, got {v}"),
    "min_effect": Field(help="the smallest improvement that counts: 5% (of the incumbent) or 0.002 (the metric's unit)"),
    # gone with the percentile bootstrap: a key that would silently do nothing is an error
    "bootstrap": Field(check=lambda _: "is no longer used: intervals are t-based (paired by seed, else Welch), whose "
                       "coverage holds at 3 to 10 runs where a percentile bootstrap's does not; remove the key"),
}


def parse_min_effect(doc: YamlDoc, path: Path_, raw: Any) -> MinEffect:
    """``5%`` (of the incumbent's value) or a number >= 0 in the metric's unit.

    Raises:
        TemplateError: a negative, non-finite or non-numeric value (file:line: key path).
    """
    at = f"{doc.path}:{doc.line(path)}: {dotted(path)}" if doc.line(path) else f"{doc.path}: {dotted(path)}"
    usage = "expected a number >= 0 in the metric's unit (e.g. 0.002) or a percentage of the incumbent's value (e.g. 5%)"
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise fail(doc, path, f"{usage}, got {raw!r}")
    if isinstance(raw, str):
        m = _PERCENT_RE.match(raw)
        if m is None:
            raise fail(doc, path, f"{usage}, got {one_line(raw)!r}")
        value = float(m.group("number"))
        if not math.isfinite(value):
            raise fail(doc, path, f"{usage}, got {one_line(raw)!r}")
        return MinEffect(value / 100.0, True, raw.strip(), at)
    if isinstance(raw, int) and abs(raw) > 1e300 or not math.isfinite(float(raw)) or raw < 0:
        raise fail(doc, path, f"{usage}, got {raw!r}")
    return MinEffect(float(raw), False, f"{raw:g}", at)


def parse_claims(doc: YamlDoc, path: Path_, data: Any, scope: ClaimScope) -> tuple[ClaimSpec, ...]:
    """Claims at ``path`` of ``doc`` (a list), checked against ``scope``.

    A claim that states no regime is allowed only when the template declares no regime keys;
    then it is judged on all its runs (see :mod:`analysis.adjudication`).

    Raises:
        TemplateError: a bad claim: unknown metric or regime key, a gate with both or neither
            of ``value``/``relative``, the candidate being the incumbent, a repeated id.
    """
    if not isinstance(data, list):
        raise fail(doc, path, f"expected a list of claims, got {type(data).__name__}")
    out: list[ClaimSpec] = []
    seen: set[str] = set()
    for i, raw in enumerate(data):
        at: Path_ = path + (i,)
        c = check_mapping(doc, at, raw, _CLAIM, what="a claim")
        if c["id"] in seen:
            raise fail(doc, at + ("id",), f"claim id '{c['id']}' is used twice")
        seen.add(c["id"])
        incumbent = c["incumbent"] if c["incumbent"] is not None else scope.incumbent
        if c["candidate"] == incumbent:
            raise fail(doc, at + ("candidate",), f"candidate '{c['candidate']}' is the incumbent; a claim compares two variants")
        if c["regime"] is None and scope.regime_keys:
            example = ", ".join(f"{k}: <value>" for k in scope.regime_keys)
            raise fail(doc, at, f"missing required key 'regime': the template declares regime keys "
                       f"({', '.join(scope.regime_keys)}), so a claim says the regime it will fly in, e.g. {{{example}}}")
        regime: dict[str, str] = {}
        for key, value in (c["regime"] or {}).items():
            ref(doc, at + ("regime", key), str(key), scope.regime_keys, "regime key")
            if isinstance(value, (dict, list)) or value is None:
                raise fail(doc, at + ("regime", key), f"expected a value (e.g. on), got {value!r}")
            regime[str(key)] = regime_value(value)
        e = check_mapping(doc, at + ("evidence",), c["evidence"], _EVIDENCE, what="evidence")
        claim_effect = _default_min_effect() if e["min_effect"] is None else \
            parse_min_effect(doc, at + ("evidence", "min_effect"), e["min_effect"])
        evidence = Evidence(min_samples=e["min_samples"], confidence=float(e["confidence"]), min_runs=e["min_runs"],
                            min_effect=claim_effect)
        improves = tuple(_improve(doc, at + ("improves", j), raw_i, scope.metrics, claim_effect)
                         for j, raw_i in enumerate(c["improves"]))
        gates = tuple(_gate(doc, at + ("gates", j), raw_g, scope.metrics) for j, raw_g in enumerate(c["gates"]))
        if not improves and not gates:
            raise fail(doc, at, "a claim needs at least one entry under 'improves' or 'gates'")
        out.append(ClaimSpec(id=c["id"], candidate=c["candidate"], incumbent=incumbent, regime=regime,
                             improves=improves, gates=gates, evidence=evidence, description=c["description"],
                             line=doc.line(at)))
    return tuple(out)


def _improve(doc: YamlDoc, path: Path_, raw: Any, metrics: tuple[str, ...], claim_effect: MinEffect) -> Improve:
    i = check_mapping(doc, path, raw, _IMPROVE, what="{metric, direction, min_effect}")
    metric = ref(doc, path + ("metric",), i["metric"], metrics, "metric")
    if i["min_effect"] is not None:
        effect = parse_min_effect(doc, path + ("min_effect",), i["min_effect"])
    else:  # the claim's (evidence.min_effect), else the default; an error names this improvement
        line = doc.line(path)
        where = f"{doc.path}:{line}: {dotted(path)}" if line else f"{doc.path}: {dotted(path)}"
        effect = claim_effect if claim_effect.at else MinEffect(claim_effect.value, claim_effect.relative,
                                                                claim_effect.text, f"{where} (the default min_effect)")
    return Improve(metric=metric, direction=i["direction"], min_effect=effect)


def _gate(doc: YamlDoc, path: Path_, raw: Any, metrics: tuple[str, ...]) -> Gate:
    g = check_mapping(doc, path, raw, _GATE, what="{metric, op, value | relative}")
    metric = ref(doc, path + ("metric",), g["metric"], metrics, "metric")
    if (g["value"] is None) == (g["relative"] is None):
        have = "both" if g["value"] is not None else "neither"
        raise fail(doc, path, f"a gate needs exactly one of 'value' (absolute) or 'relative' (factor on the incumbent); has {have}")
    return Gate(metric=metric, op=g["op"], value=None if g["value"] is None else float(g["value"]),
                relative=None if g["relative"] is None else float(g["relative"]))


_CLAIMS_FILE = {"version": Field(int), "claims": Field(list, required=True)}


def load_claims(path: str | Path, scope: ClaimScope) -> tuple[ClaimSpec, ...]:
    """Read a claims file (a list of claims, or a mapping with ``claims:`` and an optional
    ``version: 1``) and validate it against a template's metrics and regime keys
    (``Template.claim_scope``).

    Raises:
        TemplateError: the file cannot be read or a claim is invalid (file:line: key path).
    """
    try:
        doc = load_yaml(path)
    except YamlError as err:
        raise TemplateError(one_line(str(err))) from None
    if isinstance(doc.data, list):
        return parse_claims(doc, (), doc.data, scope)
    top = check_mapping(doc, (), doc.data, _CLAIMS_FILE, what="a claims file")
    if top["version"] is not None and top["version"] != CLAIMS_VERSION:
        raise fail(doc, ("version",), f"unsupported claims file version {top['version']}; this tool reads version {CLAIMS_VERSION}")
    return parse_claims(doc, ("claims",), top["claims"], scope)
