"""The distribution behind a claim: one ECDF panel per signal and window its metrics reduce.

For each claim, the metrics it names (claimed improvements and gates) are grouped by the
signal and window they reduce; each group whose metrics read the distribution (percentiles,
median, extremes, fractions below or above a floor, means) gets a panel with the candidate's
and the incumbent's ECDF, pooled over the runs the verdict used, from the quantile sketches of
``distributions.json``. A percentile is drawn where it sits (its value at its level), a
fraction below a floor at the floor, and every gate's bound where it applies: a bound on a
percentile as a vertical line, a bound on a fraction below a floor as a horizontal one.
"""
from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from analysis.contract.folder import Checkin
from analysis.contract.records import MetricRecord, Verdict
from analysis.plots import reference
from analysis.plots.distribution import Curve, DistributionFigure, Mark, Panel, pooled
from analysis.plots.overlay import Style, assign_styles
from analysis.plots.text import short_name

#: reducers whose value is a point of the ECDF: the level it sits at
_LEVELS = {"median": 0.5, "min": 0.0, "max": 1.0}
#: reducers whose value is a fraction of samples below / above a floor
_FRACTIONS = {"frac_below": "below", "frac_above": "above"}
#: reducers whose value (and bound) is in the signal's unit, without a level
_IN_UNIT = {"mean", "rms", "max_abs"}
#: Characters of a claim id in a distribution figure's title (the caption prints it whole).
CLAIM_IN_TITLE = 48


def level_of(reducer: str) -> float | None:
    """The ECDF level of a percentile-like reducer (``p99`` -> 0.99), None for others."""
    if reducer in _LEVELS:
        return _LEVELS[reducer]
    m = re.fullmatch(r"p(\d+(?:\.\d+)?)", reducer)
    return float(m.group(1)) / 100 if m else None


def drawable(reducer: str) -> bool:
    """A metric the ECDF of its signal shows."""
    return level_of(reducer) is not None or reducer in _FRACTIONS or reducer in _IN_UNIT


def in_signal_unit(reducer: str) -> bool:
    """A metric whose value (and a gate's bound on it) is a value of its signal: a line on the
    signal's overlay (a percentile, an extreme, a mean), not a fraction or a duration."""
    return level_of(reducer) is not None or reducer in _IN_UNIT


@dataclass(frozen=True)
class _Metric:
    name: str
    record: MetricRecord


def styles(checkin: Checkin) -> dict[str, Style]:
    """The check-in's figure styles (the same colours as its overlays)."""
    reference = next((dict(r.regime) for r in checkin.runs if r.variant == checkin.incumbent), None)
    dashed = {r.variant for r in checkin.runs if reference is not None and dict(r.regime) != reference}
    return assign_styles(checkin.variants, checkin.incumbent, dashed)


def _groups(checkin: Checkin, verdict: Verdict) -> dict[tuple[str, str], list[_Metric]]:
    names = list(dict.fromkeys([*(i.metric for i in verdict.improvements), *(g.metric for g in verdict.gates)]))
    out: dict[tuple[str, str], list[_Metric]] = {}
    for name in names:
        rec = next((m for m in checkin.metrics if m.metric == name and m.window is not None), None)
        if rec is None or not drawable(rec.reducer) or rec.window is None:
            continue
        out.setdefault((rec.signal, rec.window), []).append(_Metric(name, rec))
    return out


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def _marks(checkin: Checkin, verdict: Verdict, metrics: Sequence[_Metric], styles: Mapping[str, Style],
           runs: Mapping[str, Sequence[str]]) -> list[Mark]:
    gates = {g.metric: g for g in verdict.gates}
    marks: list[Mark] = []

    def gate_line(kind: str, x: float | None, y: float | None, name: str, op: str, bound: float) -> Mark:
        style = reference.gate(sum(1 for k in marks if k.label.startswith("gate ")))  # each gate of a panel its own
        return Mark(kind, x, y, f"gate {name} {op} {_fmt(bound)}", style.colour, style)

    for m in metrics:
        reducer, gate = m.record.reducer, gates.get(m.name)
        level = level_of(reducer)
        if level is not None:
            marks.append(Mark("hline", None, level, "", reference.LEVEL.colour, reference.LEVEL))
            for variant in (verdict.incumbent, verdict.candidate):
                value = checkin.mean(variant, m.name, runs[variant])
                if value is not None:
                    marks.append(Mark("point", value, level, f"{m.name} ({reducer})", styles[variant].colour))
            if gate is not None and gate.threshold is not None:
                marks.append(gate_line("vline", gate.threshold, None, m.name, gate.op, gate.threshold))
        elif reducer in _FRACTIONS:
            floor = m.record.params.get("floor")
            if not isinstance(floor, (int, float)):
                continue
            style = reference.floor(0)
            marks.append(Mark("vline", float(floor), None, f"floor {_fmt(float(floor))} ({m.name})", style.colour, style))
            below = _FRACTIONS[reducer] == "below"
            for variant in (verdict.incumbent, verdict.candidate):
                value = checkin.mean(variant, m.name, runs[variant])
                if value is not None:
                    marks.append(Mark("point", float(floor), value if below else 1 - value, f"{m.name} ({reducer})",
                                      styles[variant].colour))
            if gate is not None and gate.threshold is not None:
                y = gate.threshold if below else 1 - gate.threshold
                marks.append(gate_line("hline", None, y, m.name, gate.op, gate.threshold))
        elif gate is not None and gate.threshold is not None:
            marks.append(gate_line("vline", gate.threshold, None, m.name, gate.op, gate.threshold))
    # a point marks one statistic; its legend entry is the variant's curve
    return [Mark(k.kind, k.x, k.y, "" if k.kind == "point" else k.label, k.colour, k.ref) for k in marks]


def distribution_figure(checkin: Checkin, verdict: Verdict, labels: Mapping[str, str]) -> DistributionFigure | None:
    """The claim's distribution figure, or None when none of its metrics has a sketched
    distribution (a check-in of schema version 2, or only time and count metrics).

    Args:
        labels: variant -> how the report prints it (shortened names).
    """
    palette = styles(checkin)
    runs = {verdict.candidate: list(verdict.candidate_runs), verdict.incumbent: list(verdict.incumbent_runs)}
    panels = []
    for (signal, window), metrics in _groups(checkin, verdict).items():
        curves = []
        unit = ""
        for variant in (verdict.incumbent, verdict.candidate):
            sketches = checkin.distribution(variant, signal, window, runs[variant])
            if not sketches or variant not in palette:
                continue
            unit = sketches[0].unit
            x, f, lo, hi = pooled(checkin.levels, [(d.quantiles, d.n) for d in sketches])
            st = palette[variant]
            curves.append(Curve(labels.get(variant, variant), st.colour, st.linestyle, max(1.4, st.linewidth * 0.8),
                                x, f, lo, hi, len(sketches), sum(d.n for d in sketches)))
        if not curves:
            continue
        names = ", ".join(m.name for m in metrics)
        panels.append(Panel(title=f"{signal} in {window} ({names})", xlabel=f"{signal} [{unit}]" if unit else signal,
                            curves=tuple(curves), marks=tuple(_marks(checkin, verdict, metrics, palette, runs))))
    if not panels:
        return None
    # the claim id shortened (start and end kept) so the phrase after it always prints whole
    return DistributionFigure(title=f"{short_name(verdict.claim_id, CLAIM_IN_TITLE)}: distributions of the claimed "
                                    "metrics' signals", panels=tuple(panels))


def zooms(checkin: Checkin, verdict: Verdict) -> list[str]:
    """The zoom the claim's section shows (a list of at most one figure name): the check-in's
    zoom onto the window of the first claimed metric that has one, the metrics that decided
    first: failed gates, then claimed improvements, then the other gates."""
    failed = [g.metric for g in verdict.gates if g.passed is False]
    names = list(dict.fromkeys([*failed, *(i.metric for i in verdict.improvements), *(g.metric for g in verdict.gates)]))
    for name in names:
        rec = next((m for m in checkin.metrics if m.metric == name and m.window is not None), None)
        if rec is None:
            continue
        hit = next((f.name for f in checkin.figures if f.zoom_of and (f.signal, f.window) == (rec.signal, rec.window)),
                   None)
        if hit is not None:
            return [hit]
    return []
