"""A check-in folder as documents: written by the Orchestrator, read by every later stage.

:func:`load_checkin` reads and checks a folder into a :class:`Checkin` of typed records
(:mod:`analysis.contract.records`); the ``*_document`` functions give the JSON each file
holds, so writer and reader agree by construction. :meth:`Checkin.headline` (and
:meth:`Checkin.values`, :meth:`Checkin.mean` on top of it) read "the value of a metric for a
variant" from :mod:`analysis.contract.headline`, its one definition, so the report, the wiki
blocks, the wiki check and the history can never disagree about a number.
"""
from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analysis.contract.headline import Headline, change, headline
from analysis.contract.layout import CheckinPaths, ledger_dir, report_dir, slot_of
from analysis.contract.records import (
    QUANTILE_LEVELS,
    READ_VERSIONS,
    SCHEMA_VERSION,
    Adjudication,
    ContractError,
    DistributionRecord,
    Json,
    Manifest,
    MetricRecord,
    RunRecord,
    Verdict,
)
from analysis.inference import Interval
from analysis.provenance import git_commit, sha256_file

#: Names accepted as file-name parts (figures, experiments): no separators, no ``..``.
SAFE_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


@dataclass(frozen=True)
class Figure:
    """One figure of a check-in, paths resolved against the check-in folder."""

    name: str
    title: str
    description: str
    png: Path | None   # None: a figure only the report shows
    pdf: Path
    sha256_png: str | None
    sha256_pdf: str
    signal: str = ""
    headline: bool = False
    zoom_of: str | None = None
    window: str | None = None
    data: Path | None = None   # the page's data (:mod:`analysis.contract.traces`); None: none written


# --- documents -----------------------------------------------------------------------

def metrics_document(records: Sequence[MetricRecord], regime_keys: Sequence[str]) -> dict[str, Json]:
    """What ``metrics.json`` holds."""
    return {"schema_version": SCHEMA_VERSION, "regime_keys": list(regime_keys), "records": [r.to_dict() for r in records]}


def distributions_document(records: Sequence[DistributionRecord]) -> dict[str, Json]:
    """What ``distributions.json`` holds: the quantile levels once, then one record per run,
    signal and window."""
    return {"schema_version": SCHEMA_VERSION, "levels": list(QUANTILE_LEVELS), "records": [r.to_dict() for r in records]}


def runs_document(runs: Sequence[RunRecord]) -> dict[str, Json]:
    """What ``runs.json`` holds."""
    return {"schema_version": SCHEMA_VERSION, "runs": [r.to_dict() for r in runs]}


def flat_row(record: MetricRecord, regime_keys: Sequence[str]) -> dict[str, Json]:
    """One row of metrics.csv / metrics.parquet: the regime as a column per key, the reducer's
    parameters as JSON text."""
    row = record.to_dict()
    regime = row.pop("regime")
    row["params"] = json.dumps(row["params"], sort_keys=True)
    out: dict[str, Json] = {}
    for key, value in row.items():
        out[key] = value
        if key == "seed":
            out.update({k: regime.get(k) for k in regime_keys})
    return out


def _version_of(doc: Any, path: Path) -> int:
    if isinstance(doc, list):
        return 1
    if not isinstance(doc, dict):
        raise ContractError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    version = doc.get("schema_version", 1)
    if not isinstance(version, int) or isinstance(version, bool):
        raise ContractError(f"{path}: schema_version {version!r} is not an integer")
    return version


def _check_version(doc: Any, path: Path) -> dict[str, Any]:
    version = _version_of(doc, path)
    if version not in READ_VERSIONS:
        old = " (written before the typed check-in contract)" if version == 1 else ""
        readable = " and ".join(map(str, READ_VERSIONS))
        raise ContractError(f"{path}: check-in schema version {version}{old}; this tool reads versions "
                            f"{readable}: run the check-in again (`checkin run`) to rewrite it")
    assert isinstance(doc, dict)
    return doc


def read_json(path: Path, what: str) -> Any:
    """A JSON file, or a :class:`ContractError` naming it (missing, unreadable, not JSON)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ContractError(f"{path}: missing ({what}); is this a check-in folder?") from None
    except OSError as err:
        raise ContractError(f"{path}: cannot read: {err.strerror or err}") from err
    try:
        return json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ContractError(f"{path}: not valid JSON ({err})") from None


def parse_manifest(doc: Any, path: Path) -> Manifest:
    return Manifest.from_dict(_check_version(doc, path), str(path))


def parse_metrics(doc: Any, path: Path) -> tuple[MetricRecord, ...]:
    data = _check_version(doc, path)
    records = data.get("records")
    if not isinstance(records, list):
        raise ContractError(f"{path}: records: expected a list")
    return tuple(MetricRecord.from_dict(r, f"{path}: records[{i}]") for i, r in enumerate(records))


def parse_runs(doc: Any, path: Path) -> tuple[RunRecord, ...]:
    data = _check_version(doc, path)
    runs = data.get("runs")
    if not isinstance(runs, list):
        raise ContractError(f"{path}: runs: expected a list")
    return tuple(RunRecord.from_dict(r, f"{path}: runs[{i}]") for i, r in enumerate(runs))


def parse_distributions(doc: Any, path: Path) -> tuple[tuple[float, ...], tuple[DistributionRecord, ...]]:
    """The levels and the records of ``distributions.json``."""
    data = _check_version(doc, path)
    levels, records = data.get("levels"), data.get("records")
    if not isinstance(levels, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in levels) \
            or any(b <= a for a, b in zip(levels, levels[1:], strict=False)) or (levels and not 0 <= levels[0] <= levels[-1] <= 1):
        raise ContractError(f"{path}: levels: expected increasing probabilities in [0, 1]")
    if not isinstance(records, list):
        raise ContractError(f"{path}: records: expected a list")
    return (tuple(float(x) for x in levels),
            tuple(DistributionRecord.from_dict(r, f"{path}: records[{i}]", len(levels)) for i, r in enumerate(records)))


def parse_adjudication(doc: Any, path: Path) -> Adjudication:
    return Adjudication.from_dict(_check_version(doc, path), str(path))


# --- the loaded folder ---------------------------------------------------------------

@dataclass(frozen=True)
class Checkin:
    """A loaded check-in folder: typed records and read-only helpers."""

    path: Path
    manifest: Manifest
    metrics: tuple[MetricRecord, ...]
    runs: tuple[RunRecord, ...]
    figures: tuple[Figure, ...]
    adjudication: Adjudication | None = None
    distributions: tuple[DistributionRecord, ...] = ()
    levels: tuple[float, ...] = QUANTILE_LEVELS
    _runs_by_id: dict[str, RunRecord] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._runs_by_id.update({r.run: r for r in self.runs})

    @property
    def paths(self) -> CheckinPaths:
        return CheckinPaths(self.path)

    @property
    def checkin_id(self) -> str:
        return self.manifest.checkin_id

    def commit(self, project: str | os.PathLike[str] | None = None) -> str:
        """The git commit an output of this check-in names: its project's
        (:func:`analysis.provenance.git_commit`) when ``project`` is given, else the one the
        check-in recorded (its manifest's, the project's at check-in time)."""
        return git_commit(project) if project is not None else self.manifest.git_commit

    @property
    def slot(self) -> str:
        """``AM0930`` / ``PM0130`` (``-2``...) from ``checkin_id``, for pairing with its report."""
        slot = slot_of(self.checkin_id)
        if slot is None:
            raise ContractError(f"{self.paths.manifest}: checkin_id '{self.checkin_id}' is not "
                                "'checkin_<AM|PM><HHMM>' (e.g. checkin_PM0130)")
        return slot

    @property
    def experiment(self) -> str:
        return self.manifest.experiment

    @property
    def incumbent(self) -> str:
        return self.manifest.incumbent

    @property
    def regime_keys(self) -> tuple[str, ...]:
        return self.manifest.regime_keys

    @property
    def ledger_dir(self) -> Path:
        """The folder of the ledgers (CLAIMS.md, claims.jsonl) that judge this check-in."""
        return ledger_dir(self.path)

    @property
    def report_dir(self) -> Path:
        return report_dir(self.path.absolute(), self.checkin_id)

    @property
    def verdicts(self) -> tuple[Any, ...] | None:
        """The recorded verdicts (``verdicts.json``), None before ``checkin adjudicate``."""
        return None if self.adjudication is None else self.adjudication.verdicts

    @property
    def variants(self) -> list[str]:
        """Variant names in first-seen order of runs.json, the incumbent first."""
        seen = list(dict.fromkeys([*(r.variant for r in self.runs), *(m.variant for m in self.metrics)]))
        if self.incumbent in seen:
            seen.remove(self.incumbent)
            seen.insert(0, self.incumbent)
        return seen

    @property
    def metric_names(self) -> list[str]:
        return list(dict.fromkeys(m.metric for m in self.metrics))

    def figure(self, name: str) -> Figure | None:
        return next((f for f in self.figures if f.name == name), None)

    def run(self, run_id: str) -> RunRecord | None:
        return self._runs_by_id.get(run_id)

    def runs_of(self, variant: str) -> list[RunRecord]:
        return [r for r in self.runs if r.variant == variant]

    def unit(self, metric: str) -> str:
        return next((m.unit for m in self.metrics if m.metric == metric), "")

    def distribution(self, variant: str, signal: str, window: str,
                     runs: Iterable[str] | None = None) -> list[DistributionRecord]:
        """The per-run quantile sketches of ``signal`` in ``window`` for ``variant`` (optionally
        only of the given run ids), those with samples only."""
        wanted = None if runs is None else set(runs)
        return [d for d in self.distributions if d.variant == variant and d.signal == signal and d.window == window
                and d.quantiles and (wanted is None or d.run in wanted)]

    def records(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> list[MetricRecord]:
        """The metric records of ``variant`` (optionally only of the given run ids)."""
        wanted = None if runs is None else set(runs)
        return [m for m in self.metrics
                if m.variant == variant and m.metric == metric and (wanted is None or m.run in wanted)]

    def headline(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> Headline:
        """The headline value of ``metric`` for ``variant`` (optionally over the given run ids
        only) with what it rests on: :mod:`analysis.contract.headline`, the one definition."""
        return headline(self.metrics, variant, metric, runs=self._runs_by_id, only=runs)

    def values(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> list[float]:
        """The per-run values the headline value is made of, in record order."""
        return list(self.headline(variant, metric, runs).values)

    def mean(self, variant: str, metric: str, runs: Iterable[str] | None = None) -> float | None:
        """The headline value, None when no run has a usable one."""
        return self.headline(variant, metric, runs).value

    def change(self, variant: str, metric: str, reference: str | None = None) -> Interval | None:
        """The interval of ``variant``'s headline value minus ``reference``'s (default the
        incumbent's): :func:`analysis.contract.headline.change`, paired by seed when it can be."""
        ref = self.headline(reference or self.incumbent, metric)
        return change(self.headline(variant, metric), ref, {r.run: r.seed for r in self.runs})



#: gate operator -> the direction a gate says is safer
_GATE_BETTER = {"<=": "lower", "<": "lower", ">=": "higher", ">": "higher"}


def better_directions(checkin: Checkin, verdicts: Sequence[Verdict] | None = None) -> dict[str, str]:
    """Metric -> ``lower`` / ``higher``: which way is better. The metric's own ``direction`` in
    the template, else the first verdict whose claim improves it (its direction), else the first
    that gates it (``<=`` / ``<`` lower, ``>=`` / ``>`` higher); no entry when nothing says.
    ``verdicts``: the ones to read (default the check-in's recorded ones). The report colours its
    changes and the history orients its steps by this one rule."""
    out: dict[str, str] = {}
    chosen = (checkin.verdicts or ()) if verdicts is None else verdicts
    for v in chosen:
        for imp in v.improvements:
            out.setdefault(imp.metric, imp.direction)
    for v in chosen:
        for gate in v.gates:
            if gate.op in _GATE_BETTER:
                out.setdefault(gate.metric, _GATE_BETTER[gate.op])
    out.update({m.name: m.direction for m in checkin.manifest.metrics if m.direction})
    return out


def resolve_in(base: Path, rel: str | os.PathLike[str], path: Path, what: str) -> Path:
    """``rel`` against ``base``, refusing anything that leaves ``base``."""
    target = (base / rel).resolve()
    root = base.resolve()
    if target != root and root not in target.parents:
        raise ContractError(f"{path}: {what} '{rel}' points outside {base}")
    return target


def _figures(root: Path, manifest: Manifest, mpath: Path, verify: bool) -> tuple[Figure, ...]:
    out = []
    for i, fig in enumerate(manifest.figures):
        if not SAFE_NAME_RE.match(fig.name) or ".." in fig.name:
            raise ContractError(f"{mpath}: figures[{i}]: name '{fig.name}' is not a plain file name")
        files: dict[str, Path | None] = {"png": None, "data": None}
        for kind, rel, want in (("png", fig.png, fig.sha256_png), ("pdf", fig.pdf, fig.sha256_pdf),
                                ("data", fig.data, fig.sha256_data)):
            if rel is None:
                continue
            p = resolve_in(root, rel, mpath, f"figures[{i}].{kind}")
            if verify:
                if not p.is_file():
                    raise ContractError(f"{mpath}: figure '{fig.name}': {kind} file {p} is missing")
                if sha256_file(p) != want:
                    raise ContractError(f"{p}: figure '{fig.name}' ({kind}) does not match the manifest's sha256; "
                                        "it changed after the check-in")
            files[kind] = p
        pdf = files["pdf"]
        assert pdf is not None
        out.append(Figure(fig.name, fig.title, fig.description, files["png"], pdf, fig.sha256_png, fig.sha256_pdf,
                          signal=fig.signal, headline=fig.headline, zoom_of=fig.zoom_of, window=fig.window,
                          data=files["data"]))
    return tuple(out)


def load_checkin(checkin_dir: str | os.PathLike[str], *, verify_figures: bool = True) -> Checkin:
    """Read and check a check-in folder.

    Args:
        checkin_dir: the folder holding ``manifest.json``.
        verify_figures: check every figure file against the manifest's sha256.

    Returns:
        The :class:`Checkin`, with the adjudication from ``verdicts.json`` when present.

    Raises:
        ContractError: a missing or malformed file, an older schema version, a record without
            its keys, a figure path outside the folder or whose hash does not match.
    """
    root = Path(checkin_dir)
    if not root.is_dir():
        raise ContractError(f"{root}: not a folder (expected a check-in folder with manifest.json)")
    paths = CheckinPaths(root)
    manifest = parse_manifest(read_json(paths.manifest, "the check-in manifest"), paths.manifest)
    metrics = parse_metrics(read_json(paths.metrics_json, "the metric records"), paths.metrics_json)
    runs = parse_runs(read_json(paths.runs_json, "the run records"), paths.runs_json)
    figures = _figures(root, manifest, paths.manifest, verify_figures)
    adjudication = None
    if paths.verdicts_json.exists():
        adjudication = parse_adjudication(read_json(paths.verdicts_json, "the claim verdicts"), paths.verdicts_json)
    levels: tuple[float, ...] = QUANTILE_LEVELS
    distributions: tuple[DistributionRecord, ...] = ()
    if manifest.schema_version >= 3:  # version 2 wrote none
        levels, distributions = parse_distributions(read_json(paths.distributions_json, "the signal distributions"),
                                                    paths.distributions_json)
    return Checkin(path=root, manifest=manifest, metrics=metrics, runs=runs, figures=figures, adjudication=adjudication,
                   distributions=distributions, levels=levels)
