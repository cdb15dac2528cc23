"""A minimal private reader of a template's ``claims:`` list (temporary).

Used only while ``analysis.checkin.template`` (the real template and claims loader) is not
importable. It mirrors the names of that loader's dataclasses (ClaimSpec, Improve, Gate,
Evidence) so the adjudicator does not care which one produced the specs. Once the loader
lands, :func:`analysis.report.claims.claim_specs` uses it and this module is dead code.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from analysis.errors import CheckinError
from analysis.yamlio import Field, check_fields, load_yaml


class FallbackClaimsError(CheckinError):
    """A claims list that does not fit docs/architecture.md section 5."""


@dataclass(frozen=True)
class Improve:
    metric: str
    direction: str


@dataclass(frozen=True)
class Gate:
    metric: str
    op: str
    value: float | None
    relative: float | None


@dataclass(frozen=True)
class Evidence:
    min_samples: int = 0
    confidence: float = 0.95
    bootstrap: int = 2000


@dataclass(frozen=True)
class ClaimSpec:
    id: str
    candidate: str
    incumbent: str | None
    regime: dict[str, str]
    improves: tuple[Improve, ...]
    gates: tuple[Gate, ...]
    evidence: Evidence
    description: str
    line: int | None


_CLAIM = {
    "id": Field(str, required=True), "candidate": Field(str, required=True), "incumbent": Field(str),
    "regime": Field(dict, required=True), "improves": Field(list, default=[]), "gates": Field(list, default=[]),
    "evidence": Field(dict, default={}), "description": Field(str, default=""),
}
_IMPROVE = {"metric": Field(str, required=True), "direction": Field(str, required=True, choices=("lower", "higher"))}
_GATE = {"metric": Field(str, required=True), "op": Field(str, required=True, choices=("<=", "<", ">=", ">")),
         "value": Field(float), "relative": Field(float)}
_EVIDENCE = {"min_samples": Field(int, default=0), "confidence": Field(float, default=0.95),
             "bootstrap": Field(int, default=2000)}


def read_claims(path: Path, checkin_dir: Path) -> list[ClaimSpec]:
    """Claims from ``path`` (a template with ``claims:``/``claims_file:`` or a claims file).

    Raises:
        YamlError / FallbackClaimsError: the file cannot be read or does not fit the schema.
    """
    doc = load_yaml(path)
    data: Any = doc.data
    if isinstance(data, dict) and "claims" not in data and data.get("claims_file"):
        return read_claims(checkin_dir / "claims.yaml", checkin_dir)
    items = data.get("claims", []) if isinstance(data, dict) else data
    if not isinstance(items, list):
        raise FallbackClaimsError(f"{path}: claims: expected a list of claims")
    out = []
    for i, raw in enumerate(items):
        where = ("claims", i)
        c = check_fields(doc, where, raw, _CLAIM, what="a claim")
        improves = tuple(Improve(**check_fields(doc, where + ("improves", j), x, _IMPROVE))
                         for j, x in enumerate(c["improves"]))
        gates = []
        for j, g in enumerate(c["gates"]):
            g = check_fields(doc, where + ("gates", j), g, _GATE)
            if (g["value"] is None) == (g["relative"] is None):
                raise doc.error(where + ("gates", j), "a gate needs exactly one of 'value' (absolute) or 'relative' (factor)")
            gates.append(Gate(**g))
        ev = Evidence(**check_fields(doc, where + ("evidence",), c["evidence"] or {}, _EVIDENCE))
        out.append(ClaimSpec(c["id"], c["candidate"], c["incumbent"], dict(c["regime"]), improves, tuple(gates),
                             ev, c["description"], doc.line(where)))
    return out
