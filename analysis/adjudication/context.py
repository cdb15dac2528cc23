"""What one claim is judged on: its variants' runs in its regime, and their values by seed."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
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
    """One claim on one check-in: its variants' runs in the regime (``cand_runs``/``inc_runs``:
    any status; ``cand_ok``/``inc_ok``: those flown ``ok``), the runs its numbers rest on
    (``cand_used``/``inc_used``) and, once judged, its improvements and gates."""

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

    @property
    def metrics(self) -> list[str]:
        """Every metric the claim names: its improvements' and its gates'."""
        return list(dict.fromkeys([i.metric for i in self.spec.improves] + [g.metric for g in self.spec.gates]))

    def used(self, variant: str, runs: Sequence[str]) -> list[str]:
        """The runs of ``runs`` whose values the Headline rule uses for every metric the claim
        names (:func:`analysis.contract.headline.headline`: not damaged, a value, coverage):
        the runs a claim's numbers rest on, which its run counts and intervals use (a gate: every
        run with a usable value of its own metric, :func:`.claim.gate`)."""
        keep = set(runs)
        for metric in self.metrics:
            keep &= set(self.checkin.headline(variant, metric, runs).runs)
        return [r for r in runs if r in keep]

    def left_out(self, variant: str, runs: Sequence[str]) -> dict[str, list[str]]:
        """Why each of ``runs`` is not among :meth:`used`: the Headline's exclusions, per run."""
        out: dict[str, list[str]] = {}
        for metric in self.metrics:
            for ex in self.checkin.headline(variant, metric, runs).excluded:
                out.setdefault(ex.run, [])
                if ex.why not in out[ex.run]:
                    out[ex.run].append(ex.why)
        return out

    @cached_property
    def cand_used(self) -> list[str]:
        return self.used(self.spec.candidate, self.cand_ok)

    @cached_property
    def inc_used(self) -> list[str]:
        return self.used(self.incumbent, self.inc_ok)

    def values(self, variant: str, metric: str, runs: Sequence[str]) -> tuple[list[float], list[int | str | None]]:
        """The values ``metric``'s headline rests on for ``variant`` over ``runs``, and each one's seed."""
        h = self.checkin.headline(variant, metric, runs)
        seeds: list[int | str | None] = [run.seed if (run := self.checkin.run(r)) is not None else None for r in h.runs]
        return list(h.values), seeds
