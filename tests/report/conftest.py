"""A complete check-in folder per docs/architecture.md section 4, written by hand.

The numbers follow the reference case of DESIGN.md: lowering the Gamma onset floor
0.05 -> 0.020 with targeting ON improves tracking (pe_p99 0.178 -> 0.107 m) while flying into
a reach singularity (99.6 % of the window below the s_min_J floor, coverage below 0.99, z_b
tripled). ``damping_seeds`` has five seeds whose pe_p99 scatter around the incumbent's (its
bootstrap CI straddles zero); ``gentle`` is a plain improvement that passes every gate;
``low_onset_off`` exists only with targeting OFF (a proxy for the regime rule).
"""
from __future__ import annotations

import copy
import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from analysis.contract.records import (
    QUANTILE_LEVELS,
    SCHEMA_VERSION,
    CacheUse,
    DistributionRecord,
    FigureRecord,
    FileRef,
    LogEntry,
    Manifest,
    MetricRecord,
    RunRecord,
    WitnessSummary,
)
from analysis.provenance import sha256_file

UNITS = {
    "pe_p99": "m", "pe_median": "m", "s_min_J_min": "", "s_min_J_frac_below": "",
    "s_min_G_min": "", "coverage": "", "reach_p99": "m", "z_b_p99": "",
}

#: variant -> targeting, list of per-seed metric dicts
BASE_VARIANTS: dict[str, dict[str, Any]] = {
    "incumbent": {"targeting": "on", "params": {"controller.base.gamma_regularization.floor": 0.05}, "seeds": [
        {"pe_p99": 0.178, "pe_median": 0.156, "s_min_J_min": 0.0279, "s_min_J_frac_below": 0.0,
         "s_min_G_min": 0.031, "coverage": 0.995, "reach_p99": 0.32, "z_b_p99": 0.0102}]},
    "low_onset": {"targeting": "on", "params": {"controller.base.gamma_regularization.floor": 0.02}, "seeds": [
        {"pe_p99": 0.107, "pe_median": 0.074, "s_min_J_min": 1.44e-6, "s_min_J_frac_below": 0.996,
         "s_min_G_min": 2.1e-6, "coverage": 0.962, "reach_p99": 0.465, "z_b_p99": 0.0311}]},
    "incumbent_off": {"targeting": "off", "params": {"controller.base.gamma_regularization.floor": 0.05}, "seeds": [
        {"pe_p99": 0.090, "pe_median": 0.061, "s_min_J_min": 0.011, "s_min_J_frac_below": 0.597,
         "s_min_G_min": 0.012, "coverage": 1.0, "reach_p99": 0.41, "z_b_p99": 0.0080}]},
    "low_onset_off": {"targeting": "off", "params": {"controller.base.gamma_regularization.floor": 0.02}, "seeds": [
        {"pe_p99": 0.081, "pe_median": 0.055, "s_min_J_min": 0.024, "s_min_J_frac_below": 0.027,
         "s_min_G_min": 0.026, "coverage": 1.0, "reach_p99": 0.36, "z_b_p99": 0.0079}]},
    "gentle": {"targeting": "on", "params": {"controller.ee.gain": 1.2}, "seeds": [
        {"pe_p99": 0.150, "pe_median": 0.131, "s_min_J_min": 0.030, "s_min_J_frac_below": 0.0,
         "s_min_G_min": 0.033, "coverage": 0.998, "reach_p99": 0.33, "z_b_p99": 0.0110}]},
    "damping_seeds": {"targeting": "on", "params": {"controller.base.gamma_regularization.damping": 1e-3}, "seeds": [
        {"pe_p99": v, "pe_median": 0.150 + d, "s_min_J_min": 0.028, "s_min_J_frac_below": 0.0,
         "s_min_G_min": 0.030, "coverage": 0.996, "reach_p99": 0.321, "z_b_p99": 0.0101}
        for v, d in [(0.170, 0.001), (0.186, 0.004), (0.175, -0.002), (0.183, 0.003), (0.172, 0.0)]]},
}

CLAIMS_YAML = """\
claims:
  - id: low_onset_beats_incumbent
    candidate: low_onset
    regime: {targeting: on}
    description: Lower the Gamma onset floor from 0.05 to 0.020 for better EE tracking.
    improves:
      - {metric: pe_p99, direction: lower}
      - {metric: pe_median, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: coverage, op: ">=", value: 0.99}
      - {metric: reach_p99, op: "<=", value: 0.40}
      - {metric: z_b_p99, op: "<=", relative: 1.5}
    evidence: {min_samples: 1000, confidence: 0.95}
  - id: gentle_gain
    candidate: gentle
    incumbent: incumbent
    regime: {targeting: on}
    improves:
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: coverage, op: ">=", value: 0.99}
      - {metric: z_b_p99, op: "<=", relative: 1.5}
    evidence: {min_samples: 1000, confidence: 0.95}
  - id: damping_helps
    candidate: damping_seeds
    regime: {targeting: on}
    improves:
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
    evidence: {min_samples: 1000, confidence: 0.95}
  - id: low_onset_off_proxy
    candidate: low_onset_off
    regime: {targeting: on}
    improves:
      - {metric: s_min_J_frac_below, direction: lower}
    gates:
      - {metric: coverage, op: ">=", value: 0.99}
    evidence: {min_samples: 1000, confidence: 0.95}
"""

def claims_on(variants: Any) -> str:
    """:data:`CLAIMS_YAML` with only its claims on ``variants`` (adjudicating a claim that names a
    variant the check-in has no run of is refused)."""
    import yaml

    claims = yaml.safe_load(CLAIMS_YAML)["claims"]
    kept = [c for c in claims if {c["candidate"], c.get("incumbent", "incumbent")} <= set(variants)]
    return yaml.safe_dump({"claims": kept}, sort_keys=False)


TEMPLATE_HEAD = """\
version: 1
experiment: demo
runs:
  path: mcap
  regime_keys: [targeting]
  incumbent: incumbent
alignment: {clock: /breve/state, tolerance_s: 0.015}
signals:
  ee:      {topic: /breve/ee, field: position, unit: m}
  ee_ref:  {topic: /breve/ee, field: position_ref, unit: m}
  pe_vec:  {diff: [ee, ee_ref]}
  pe:      {norm: pe_vec}
  reach:   {topic: /breve/ee, field: reach, unit: m}
  in_fov:  {topic: /breve/ee, field: target_in_fov, unit: bool}
  z_b:     {topic: /breve/base, field: z_b, unit: "1"}
  s_min_J: {topic: /breve/witness, field: s_min_j, unit: "1"}
  s_min_G: {topic: /breve/witness, field: s_min_g, unit: "1"}
  phase:   {topic: /breve/mission/phase, field: phase, align: previous, tolerance_s: 0.25, unit: "1"}
windows:
  operational: {signal: phase, equals: 1}
metrics:
  pe_p99:             {reducer: p99, signal: pe, window: operational}
  pe_median:          {reducer: median, signal: pe, window: operational}
  s_min_J_min:        {reducer: min, signal: s_min_J, window: operational}
  s_min_J_frac_below: {reducer: frac_below, signal: s_min_J, window: operational, floor: 0.025}
  s_min_G_min:        {reducer: min, signal: s_min_G, window: operational}
  reach_p99:          {reducer: p99, signal: reach, window: operational}
  coverage:           {reducer: coverage, signal: in_fov, window: operational}
  z_b_p99:            {reducer: p99, signal: z_b, window: operational}
"""


def _figures(dest: Path) -> list[tuple[str, Path, Path]]:
    """Two small real matplotlib overlays (PNG + PDF), made once per session."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    t = np.linspace(0.0, 60.0, 200)
    out = []
    for name, curves in {
        "s_min_J_overlay": {"incumbent": 0.03 + 0.01 * np.cos(t / 9), "low_onset": 0.03 * np.exp(-t / 15)},
        "tracking_overlay": {"incumbent": 0.15 + 0.02 * np.sin(t / 5), "low_onset": 0.08 + 0.02 * np.sin(t / 5)},
    }.items():
        fig, ax = plt.subplots(figsize=(4, 2.5))
        for label, y in curves.items():
            ax.plot(t, y, label=label)
        ax.set_xlabel("t [s]")
        ax.legend()
        png, pdf = dest / f"{name}.png", dest / f"{name}.pdf"
        fig.savefig(png, dpi=40, metadata={"Software": None})
        fig.savefig(pdf, metadata={"CreationDate": None, "Producer": None, "Creator": None})
        plt.close(fig)
        out.append((name, png, pdf))
    return out


@pytest.fixture(scope="session")
def figure_files(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[str, Path, Path]]:
    return _figures(tmp_path_factory.mktemp("figs"))


#: per-seed relative offsets shared by every seeded variant (common random numbers: the same
#: seed moves every variant the same way), small against the improvements the claims name
SEED_OFFSETS = (-0.010, 0.005, 0.0, 0.010, -0.005)


def seeded(variant: str, jitter: tuple[str, ...] = ("pe_p99", "pe_median"), offsets: tuple[float, ...] = SEED_OFFSETS,
           scale: float = 1.0, seed_values: list[int] | None = None) -> dict[str, Any]:
    """``variant`` of :data:`BASE_VARIANTS` flown on ``len(offsets)`` seeds: each metric of
    ``jitter`` times ``1 + scale * offset`` (the others as they are)."""
    spec = copy.deepcopy(BASE_VARIANTS[variant])
    (values,) = spec["seeds"]
    spec["seeds"] = [{k: v * (1 + scale * o) if k in jitter else v for k, v in values.items()} for o in offsets]
    if seed_values is not None:
        spec["seed_values"] = seed_values
    return spec


MakeCheckin = Callable[..., Path]


@pytest.fixture
def make_checkin(tmp_path: Path, figure_files: list[tuple[str, Path, Path]]) -> MakeCheckin:
    """Factory: ``make_checkin(variants=None, claims=CLAIMS_YAML, checkin_id=..., edit=None)``.

    ``variants`` replaces :data:`BASE_VARIANTS`; ``edit(runs, metrics)`` may change the
    records before they are written. Returns the check-in folder.
    """

    def make(
        variants: dict[str, dict[str, Any]] | None = None,
        claims: str = CLAIMS_YAML,
        checkin_id: str = "checkin_PM0130",
        day: str = "logs_Dec14_26",
        finished: str = "2026-12-14T13:40:00+00:00",
        experiment: str = "demo",
        edit: Callable[[list[dict], list[dict]], None] | None = None,
        root: Path | None = None,
    ) -> Path:
        variants = copy.deepcopy(variants if variants is not None else BASE_VARIANTS)
        base = root or tmp_path
        day_dir = base / "logs" / day
        folder = day_dir / experiment / "run" / checkin_id
        (folder / "figures").mkdir(parents=True)
        logs_dir = base / "mcap"
        logs_dir.mkdir(exist_ok=True)
        runs: list[dict[str, Any]] = []
        metrics: list[dict[str, Any]] = []
        distributions: list[dict[str, Any]] = []
        for variant, spec in variants.items():
            for index, values in enumerate(spec["seeds"]):
                seed = spec.get("seed_values", range(len(spec["seeds"])))[index]
                run = f"{re.sub(r'[^A-Za-z0-9_]', 'x', variant)}_s{seed}"
                log = logs_dir / f"{run}.mcap"
                log.write_bytes(f"fake mcap {run}".encode())
                regime = {"targeting": spec["targeting"]}
                witness = WitnessSummary(n=4000, max_dev={"s_min_J": 2e-9, "s_min_G": 3e-9},
                                         tolerance={"s_min_J": 1e-6, "s_min_G": 1e-6}, flagged=(),
                                         collapse_together=values.get("s_min_J_min", 1) < 1e-3, rank_correlation=0.97)
                runs.append(RunRecord(
                    run=run, variant=variant, seed=seed, regime=regime, mission_id="breve_inspection_pass_v1",
                    params={"mission.duration": 60.0, **spec.get("params", {})}, log=str(log), sha256=sha256_file(log),
                    status="ok", witness_check=witness, samples=6000).to_dict())
                if "pe_p99" in values:  # pe uniform on [0, p99 / 0.99]: its p99 is the run's pe_p99
                    top = values["pe_p99"] / 0.99
                    distributions.append(DistributionRecord(
                        run=run, variant=variant, seed=seed, regime=regime, signal="pe", window="operational", unit="m",
                        n=4000, n_nonfinite=0, quantiles=tuple(lv * top for lv in QUANTILE_LEVELS)).to_dict())
                for metric, value in values.items():
                    reducer = metric.rsplit("_", 1)[-1]
                    metrics.append(MetricRecord(
                        run=run, variant=variant, seed=seed, regime=regime, metric=metric, value=value,
                        unit=UNITS.get(metric, ""), reducer=reducer, params={"floor": 0.025} if reducer == "below" else {},
                        signal=metric.rsplit("_", 1)[0], window="operational", n=4000, n_nonfinite=0,
                        status="ok").to_dict())
        if edit is not None:
            edit(runs, metrics)
        template = folder / "template.yaml"
        template.write_text(TEMPLATE_HEAD + claims)
        figs = []
        for name, png, pdf in figure_files:
            shutil.copy(png, folder / "figures" / png.name)
            shutil.copy(pdf, folder / "figures" / pdf.name)
            figs.append(FigureRecord(name=name, png=f"figures/{png.name}", pdf=f"figures/{pdf.name}", title=name,
                                     signal=name, sha256_png=sha256_file(png), sha256_pdf=sha256_file(pdf),
                                     variants=tuple(variants)))
        (folder / "metrics.json").write_text(json.dumps({"schema_version": SCHEMA_VERSION, "regime_keys": ["targeting"],
                                                         "records": metrics}, indent=1))
        (folder / "runs.json").write_text(json.dumps({"schema_version": SCHEMA_VERSION, "runs": runs}, indent=1))
        (folder / "distributions.json").write_text(json.dumps(
            {"schema_version": SCHEMA_VERSION, "levels": list(QUANTILE_LEVELS), "records": distributions}))
        manifest = Manifest(
            checkin_id=checkin_id, experiment=experiment, title=experiment, incumbent="incumbent",
            regime_keys=("targeting",), template=FileRef("analysis_YAMLs/templates/checkin.yaml", sha256_file(template)),
            claims_file=None, logs=tuple(LogEntry(r["log"], r["sha256"], r["run"], r["variant"], r["status"]) for r in runs),
            figures=tuple(figs), summary_metrics=("coverage", "pe_p99"), witness_check=True, date="2026-12-14",
            cache=CacheUse(0, len(runs)), started="2026-12-14T13:30:00+00:00", finished=finished,
            tool_version="0.1.0", git_commit="0123456789abcdef0123456789abcdef01234567")
        (folder / "manifest.json").write_text(json.dumps(manifest.to_dict(), indent=1))
        return folder

    return make


@pytest.fixture
def checkin_dir(make_checkin: MakeCheckin) -> Path:
    return make_checkin()
