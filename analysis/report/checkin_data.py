"""Reading one check-in folder (docs/architecture.md section 4) for the report stages.

The report, the adjudicator, the placer and the wiki check all read the same folder:
``manifest.json``, ``metrics.json``, ``runs.json``, ``figures/`` and ``template.yaml``.
:func:`load_checkin` reads and checks it once into a :class:`Checkin`; the aggregation
helpers (:meth:`Checkin.values`, :meth:`Checkin.mean`) are the single place where "the value
of a metric for a variant" is defined, so the report, the wiki blocks and the wiki check can
never disagree about a number.

A variant with several runs (seeds) has one value per run; its headline value is the mean
over the runs whose record has a finite value (see :func:`usable`).
"""
from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.errors import CheckinError
from analysis.provenance import REPO_ROOT, sha256_file

#: ``checkin_PM0130`` -> ``PM0130``: the slot that pairs a check-in with its report.
CHECKIN_ID_RE = re.compile(r"^checkin_(?P<slot>(?:AM|PM)\d{4})$")
#: Names we accept as file-name parts (figures, experiments): no separators, no ``..``.
SAFE_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")

_MANIFEST_KEYS = ("checkin_id", "experiment", "template", "logs", "figures", "day_dir")
_METRIC_KEYS = ("run", "variant", "metric", "value")
_RUN_KEYS = ("run", "variant", "targeting", "status")


class CheckinDataError(CheckinError):
    """A check-in folder that is missing a file or does not follow the contract."""


@dataclass(frozen=True)
class Figure:
    """One figure of the check-in, paths resolved against the check-in folder."""

    name: str
    png: Path | None
    pdf: Path | None
    sha256_png: str | None
    sha256_pdf: str | None


@dataclass
class Checkin:
    """A loaded check-in folder. Plain data; the helpers only read it."""

    path: Path
    manifest: dict[str, Any]
    metrics: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    figures: list[Figure]
    verdicts: list[dict[str, Any]] | None = None
    _runs_by_id: dict[str, dict[str, Any]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._runs_by_id = {str(r["run"]): r for r in self.runs}

    # --- identity -------------------------------------------------------------------
    @property
    def checkin_id(self) -> str:
        return str(self.manifest["checkin_id"])

    @property
    def slot(self) -> str:
        """``AM0930`` / ``PM0130`` from ``checkin_id`` (raises when it does not fit)."""
        m = CHECKIN_ID_RE.match(self.checkin_id)
        if not m:
            raise CheckinDataError(
                f"{self.path / 'manifest.json'}: checkin_id '{self.checkin_id}' is not "
                "'checkin_<AM|PM><HHMM>' (e.g. checkin_PM0130)"
            )
        return m.group("slot")

    @property
    def experiment(self) -> str:
        return str(self.manifest["experiment"])

    @property
    def incumbent(self) -> str | None:
        inc = self.manifest.get("incumbent")
        return None if inc is None else str(inc)

    @property
    def day_dir(self) -> Path:
        """The day folder holding CLAIMS.md (manifest ``day_dir``).

        A relative ``day_dir`` is taken against the folder three levels above the check-in
        (``<day>/<experiment>/run/checkin_X``) when that folder has the same name, else
        against the repository root.
        """
        day = Path(str(self.manifest["day_dir"]))
        if day.is_absolute():
            return day
        layout_day = self.path.resolve().parents[2] if len(self.path.resolve().parents) > 2 else None
        if layout_day is not None and layout_day.name == day.name:
            return layout_day
        return REPO_ROOT / day

    @property
    def variants(self) -> list[str]:
        """Variant names in first-seen order of runs.json, the incumbent first."""
        seen: list[str] = []
        for rec in [*self.runs, *self.metrics]:
            v = str(rec["variant"])
            if v not in seen:
                seen.append(v)
        inc = self.incumbent
        if inc in seen:
            seen.remove(inc)
            seen.insert(0, inc)
        return seen

    @property
    def metric_names(self) -> list[str]:
        names: list[str] = []
        for rec in self.metrics:
            if rec["metric"] not in names:
                names.append(str(rec["metric"]))
        return names

    def figure(self, name: str) -> Figure | None:
        return next((f for f in self.figures if f.name == name), None)

    def run(self, run_id: str) -> dict[str, Any] | None:
        return self._runs_by_id.get(str(run_id))

    def runs_of(self, variant: str) -> list[dict[str, Any]]:
        return [r for r in self.runs if str(r["variant"]) == variant]

    def unit(self, metric: str) -> str:
        return next((str(r.get("unit") or "") for r in self.metrics if r["metric"] == metric), "")

    # --- values ---------------------------------------------------------------------
    def records(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """The metric records of ``variant`` (optionally only of the given run ids)."""
        wanted = None if runs is None else {str(r) for r in runs}
        return [
            r for r in self.metrics
            if str(r["variant"]) == variant and r["metric"] == metric
            and (wanted is None or str(r["run"]) in wanted)
        ]

    def values(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> list[float]:
        """Finite values of the records (see :func:`usable`), one per run, in record order."""
        return [float(r["value"]) for r in self.records(variant, metric, runs) if usable(r)]

    def mean(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> float | None:
        """The headline value: mean over the usable runs, None when there is none."""
        vals = self.values(variant, metric, runs)
        return math.fsum(vals) / len(vals) if vals else None


def usable(record: Mapping[str, Any]) -> bool:
    """A metric record whose value can be used: a finite number.

    A record whose ``status`` is not ``ok`` but still has a value (e.g. "3 non-finite
    samples") is usable for the numbers; the adjudicator's evidence lens flags its status.
    """
    value = record.get("value")
    if value is None or isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def normalise_regime_value(value: Any) -> str:
    """``True``/``"ON"``/``"on"`` -> ``"on"``; YAML 1.1 reads a bare ``on`` as True."""
    if isinstance(value, bool):
        return "on" if value else "off"
    return str(value).strip().lower()


def _read_json(path: Path, what: str) -> Any:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise CheckinDataError(f"{path}: missing ({what}); is this a check-in folder?") from None
    except OSError as err:
        raise CheckinDataError(f"{path}: cannot read: {err.strerror or err}") from err
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise CheckinDataError(f"{path}: not valid JSON ({err})") from None


def _need(rec: Any, keys: Iterable[str], path: Path, where: str) -> None:
    if not isinstance(rec, dict):
        raise CheckinDataError(f"{path}: {where}: expected an object, got {type(rec).__name__}")
    missing = [k for k in keys if k not in rec]
    if missing:
        raise CheckinDataError(f"{path}: {where}: missing key(s) {', '.join(missing)}")


def resolve_in(base: Path, rel: str | os.PathLike, path: Path, what: str) -> Path:
    """``rel`` against ``base``, refusing anything that leaves ``base``."""
    target = (base / rel).resolve()
    root = base.resolve()
    if target != root and root not in target.parents:
        raise CheckinDataError(f"{path}: {what} '{rel}' points outside {base}")
    return target


def load_checkin(checkin_dir: str | os.PathLike, *, verify_figures: bool = True) -> Checkin:
    """Read and check a check-in folder.

    Args:
        checkin_dir: the folder holding ``manifest.json``.
        verify_figures: check every figure file against the manifest's sha256.

    Returns:
        The :class:`Checkin`, with ``verdicts`` from ``verdicts.json`` when present.

    Raises:
        CheckinDataError: a missing or malformed file, a record without its keys, a
            figure path outside the folder or whose hash does not match the manifest.
    """
    root = Path(checkin_dir)
    if not root.is_dir():
        raise CheckinDataError(f"{root}: not a folder (expected a check-in folder with manifest.json)")
    mpath = root / "manifest.json"
    manifest = _read_json(mpath, "the check-in manifest")
    _need(manifest, _MANIFEST_KEYS, mpath, "manifest")
    if not isinstance(manifest["template"], dict) or "sha256" not in manifest["template"]:
        raise CheckinDataError(f"{mpath}: template: expected {{path, sha256}}")

    metpath = root / "metrics.json"
    metrics = _read_json(metpath, "the metric records")
    if not isinstance(metrics, list):
        raise CheckinDataError(f"{metpath}: expected a JSON list of metric records")
    for i, rec in enumerate(metrics):
        _need(rec, _METRIC_KEYS, metpath, f"record [{i}]")

    rpath = root / "runs.json"
    runs = _read_json(rpath, "the run records")
    if not isinstance(runs, list):
        raise CheckinDataError(f"{rpath}: expected a JSON list of run records")
    for i, rec in enumerate(runs):
        _need(rec, _RUN_KEYS, rpath, f"run [{i}]")

    figures: list[Figure] = []
    if not isinstance(manifest["figures"], list):
        raise CheckinDataError(f"{mpath}: figures: expected a list")
    for i, fig in enumerate(manifest["figures"]):
        _need(fig, ("name",), mpath, f"figures[{i}]")
        name = str(fig["name"])
        if not SAFE_NAME_RE.match(name) or ".." in name:
            raise CheckinDataError(f"{mpath}: figures[{i}]: name '{name}' is not a plain file name")
        paths: dict[str, Path | None] = {}
        for kind in ("png", "pdf"):
            rel = fig.get(kind)
            p = resolve_in(root, rel, mpath, f"figures[{i}].{kind}") if rel else None
            if p is not None and verify_figures:
                if not p.is_file():
                    raise CheckinDataError(f"{mpath}: figure '{name}': {kind} file {p} is missing")
                want = fig.get(f"sha256_{kind}")
                if want and sha256_file(p) != want:
                    raise CheckinDataError(
                        f"{p}: figure '{name}' ({kind}) does not match the manifest's sha256; "
                        "it changed after the check-in"
                    )
            paths[kind] = p
        figures.append(Figure(name, paths["png"], paths["pdf"], fig.get("sha256_png"), fig.get("sha256_pdf")))

    vpath = root / "verdicts.json"
    verdicts = None
    if vpath.exists():
        data = _read_json(vpath, "the claim verdicts")
        verdicts = data.get("verdicts") if isinstance(data, dict) else None
        if not isinstance(verdicts, list):
            raise CheckinDataError(f"{vpath}: expected {{\"verdicts\": [...]}}")
    return Checkin(path=root, manifest=manifest, metrics=metrics, runs=runs, figures=figures, verdicts=verdicts)
