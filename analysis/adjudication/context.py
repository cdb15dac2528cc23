"""What one claim is judged on: its variants' runs in its regime, and their values by seed."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from analysis.contract.folder import Checkin
from analysis.contract.records import GateResult, ImprovementResult, RunRecord
from analysis.schema.claims import ClaimSpec


def normalise_regime_value(value: Any) -> str:
    """``True``/``"ON"``/``"on"`` -> ``"on"``; YAML 1.1 reads a bare ``on`` as True."""
    if isinstance(value, bool):
        return "on" if value else "off"
    return str(value).strip().lower()


def in_regime(run: RunRecord, regime: dict[str, str]) -> bool:
    return all(normalise_regime_value(run.regime.get(k, "unknown")) == v for k, v in regime.items())


def regime_text(regime: dict[str, str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in regime.items())


@dataclass
class Context:
    """One claim on one check-in: the runs it is judged on (``cand_runs``/``inc_runs``: in the
    regime, any status) and, once judged, its improvements and gates."""

    checkin: Checkin
    spec: ClaimSpec
    incumbent: str
    regime: dict[str, str]
    cand_runs: list[RunRecord] = field(default_factory=list)
    inc_runs: list[RunRecord] = field(default_factory=list)
    improvements: list[ImprovementResult] = field(default_factory=list)
    gates: list[GateResult] = field(default_factory=list)

    @property
    def cand_ok(self) -> list[str]:
        return [r.run for r in self.cand_runs if r.status == "ok"]

    @property
    def inc_ok(self) -> list[str]:
        return [r.run for r in self.inc_runs if r.status == "ok"]

    def values(self, variant: str, metric: str, runs: Sequence[str]) -> tuple[list[float], list[int | str | None]]:
        """The values ``metric``'s headline rests on for ``variant`` over ``runs``, and each one's seed."""
        h = self.checkin.headline(variant, metric, runs)
        seeds: list[int | str | None] = [run.seed if (run := self.checkin.run(r)) is not None else None for r in h.runs]
        return list(h.values), seeds
