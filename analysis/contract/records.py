"""The check-in contract: the records a check-in writes and every later stage reads.

One frozen, typed dataclass per record, each with ``to_dict`` (plain JSON data) and
``from_dict`` (checked: a missing key or a wrong type is one :class:`ContractError` naming the
file and the key path). The per-run work produces :class:`RunRecord` and :class:`MetricRecord`,
the Orchestrator writes them with the :class:`Manifest`; the adjudicator writes
:class:`Verdict`; the report, the placer, the wiki check and the history store read them back
through :mod:`analysis.contract.folder`. Nothing else reads or writes a check-in's JSON.

Every file carries ``schema_version`` (:data:`SCHEMA_VERSION`). Version 1 is the format written
before this contract existed (metrics.json and runs.json as bare JSON lists, one hard-wired
regime column in every record); such a folder is refused with one line naming its version.
Version 2 had no ``distributions.json`` and no figure captions, headline or zooms: it is read
(:data:`READ_VERSIONS`) with none of them. Version 3 had no coverage on metric records (read as
not measured), called a run ``damaged`` for holes in its signals too, not only for damaged bytes,
and its verdicts had no interval method, pairing, runs per side, minimum effect, runs needed or
proxy view: they are read with none.
"""
from __future__ import annotations

import math
import operator
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar, cast

from analysis.errors import CheckinError

#: The check-in folder format written by this code.
SCHEMA_VERSION = 4
#: The formats this code reads (2: before distributions.json, read as having none; 3: before
#: coverage and the verdicts' inference details, read as not measured / having none).
READ_VERSIONS = (2, 3, 4)
#: The probability levels at which the per-run work sketches each metric's signal in its
#: window (:class:`DistributionRecord`): every percent, and finer in both tails, so an ECDF
#: drawn from them is within 1 % in probability and a p99 or p1 gate sits on a level.
QUANTILE_LEVELS: tuple[float, ...] = tuple(sorted({i / 100 for i in range(101)}
                                                  | {0.001, 0.0025, 0.005, 0.995, 0.9975, 0.999}))
#: What a run's status can be: computed from an intact log, from one with damaged bytes (data
#: lost or in doubt: :class:`DamageRecord`), or not computed at all. Holes in an intact log's
#: signals are not damage: they lower the coverage of the metrics they touch.
RunStatus = Literal["ok", "damaged", "failed"]
RUN_STATUSES: tuple[RunStatus, ...] = ("ok", "damaged", "failed")
#: A JSON value (what ``params`` and reducer parameters hold).
Json = Any
#: Where a run's variant and seed were read from.
IdentitySource = Literal["metadata", "file name"]


class ContractError(CheckinError):
    """A check-in file that does not follow this contract (missing key, wrong type, old version)."""


# --- reading plain JSON data, checked -------------------------------------------------

T = TypeVar("T")


class _Doc:
    """One JSON object being read into a record: typed getters that name the key path on error."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ContractError(f"{where}: expected an object, got {type(data).__name__}")
        self.data: dict[str, Any] = data
        self.where = where

    def _get(self, key: str, types: type | tuple[type, ...], what: str, optional: bool) -> Any:
        if key not in self.data:
            if optional:
                return None
            raise ContractError(f"{self.where}: missing key '{key}'")
        value = self.data[key]
        if value is None and optional:
            return None
        if isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,)):
            raise ContractError(f"{self.where}.{key}: expected {what}, got {value!r}")
        if not isinstance(value, types):
            raise ContractError(f"{self.where}.{key}: expected {what}, got {type(value).__name__}")
        return value

    def text(self, key: str) -> str:
        return cast(str, self._get(key, str, "a string", False))

    def opt_text(self, key: str) -> str | None:
        return cast("str | None", self._get(key, str, "a string", True))

    def integer(self, key: str, default: int | None = None) -> int:
        if default is not None and key not in self.data:
            return default
        return cast(int, self._get(key, int, "an integer", False))

    def opt_integer(self, key: str) -> int | None:
        return cast("int | None", self._get(key, int, "an integer", True))

    def number(self, key: str) -> float:
        return float(self._get(key, (int, float), "a number", False))

    def opt_number(self, key: str) -> float | None:
        value = self._get(key, (int, float), "a number", True)
        return None if value is None else float(value)

    def flag(self, key: str, default: bool | None = None) -> bool:
        if default is not None and key not in self.data:
            return default
        return cast(bool, self._get(key, bool, "true/false", False))

    def opt_flag(self, key: str) -> bool | None:
        return cast("bool | None", self._get(key, bool, "true/false", True))

    def items(self, key: str, default: Sequence[Any] | None = None) -> list[Any]:
        if default is not None and key not in self.data:
            return list(default)
        return cast(list, self._get(key, list, "a list", False))

    def texts(self, key: str, default: Sequence[str] | None = None) -> tuple[str, ...]:
        items = self.items(key, default)
        for i, x in enumerate(items):
            if not isinstance(x, str):
                raise ContractError(f"{self.where}.{key}[{i}]: expected a string, got {type(x).__name__}")
        return tuple(items)

    def mapping(self, key: str, default: Mapping[str, Any] | None = None) -> dict[str, Any]:
        if default is not None and key not in self.data:
            return dict(default)
        return cast(dict, self._get(key, dict, "an object", False))

    def text_map(self, key: str, default: Mapping[str, str] | None = None) -> dict[str, str]:
        out = self.mapping(key, default)
        for k, v in out.items():
            if not isinstance(v, str):
                raise ContractError(f"{self.where}.{key}.{k}: expected a string, got {type(v).__name__}")
        return out

    def number_map(self, key: str) -> dict[str, float]:
        out: dict[str, float] = {}
        for k, v in self.mapping(key).items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) and v is not None:
                raise ContractError(f"{self.where}.{key}.{k}: expected a number, got {type(v).__name__}")
            out[k] = math.nan if v is None else float(v)
        return out

    def seed(self, key: str) -> int | str | None:
        return cast("int | str | None", self._get(key, (int, str), "an integer or a string", True))

    def each(self, key: str, default: Sequence[Any] | None = None) -> Iterator[_Doc]:
        for i, item in enumerate(self.items(key, default)):
            yield _Doc(item, f"{self.where}.{key}[{i}]")

    def choice(self, key: str, choices: Sequence[T]) -> T:
        value = self.text(key)
        if value not in choices:
            raise ContractError(f"{self.where}.{key}: '{value}' is not one of {', '.join(map(str, choices))}")
        return cast(T, value)


def _finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN/inf: a non-finite number is stored as null (a status says why)."""
    return None if value is None or not math.isfinite(value) else float(value)


def _num(value: float) -> float | None:
    return _finite_or_none(value)


def _fraction(d: _Doc, key: str) -> float | None:
    """An optional fraction in [0, 1] (absent or null: None)."""
    value = d.opt_number(key)
    if value is not None and not 0 <= value <= 1:
        raise ContractError(f"{d.where}.{key}: expected a fraction in [0, 1], got {value!r}")
    return value


# --- a run ---------------------------------------------------------------------------

@dataclass(frozen=True)
class DamageRecord:
    """Data of a log lost or in doubt (from :class:`analysis.ingest.Damage`)."""

    kind: str
    offset: int
    detail: str
    topics: tuple[str, ...] = ()
    first_ns: int | None = None
    last_ns: int | None = None
    count: int | None = None

    def to_dict(self) -> dict[str, Json]:
        return {"kind": self.kind, "offset": self.offset, "detail": self.detail, "topics": list(self.topics),
                "first_ns": self.first_ns, "last_ns": self.last_ns, "count": self.count}

    @classmethod
    def from_dict(cls, data: Any, where: str = "damage") -> DamageRecord:
        d = _Doc(data, where)
        return cls(kind=d.text("kind"), offset=d.integer("offset", 0), detail=d.text("detail"), topics=d.texts("topics", ()),
                   first_ns=d.opt_integer("first_ns"), last_ns=d.opt_integer("last_ns"), count=d.opt_integer("count"))


@dataclass(frozen=True)
class SpecNote:
    """A breach of the MCAP specification whose data still read intact: noted, not damage."""

    kind: str
    detail: str
    offset: int | None = None   # the byte offset the note is about, when one place is

    def to_dict(self) -> dict[str, Json]:
        return {"kind": self.kind, "detail": self.detail, "offset": self.offset}

    @classmethod
    def from_dict(cls, data: Any, where: str = "spec_note") -> SpecNote:
        d = _Doc(data, where)
        return cls(kind=d.text("kind"), detail=d.text("detail"), offset=d.opt_integer("offset"))


@dataclass(frozen=True)
class WitnessSummary:
    """The witness check of one run: logged witnesses against the Pinocchio recomputation.

    ``max_dev[q]`` is the largest |recomputed - logged| of quantity ``q`` (NaN when nothing
    could be compared), ``tolerance[q]`` its bound, ``flagged`` one message per quantity over
    its bound. ``collapse_together``: s_min_J fell below ``collapse_floor`` with ``partner``
    collapsing with it (s_min_G for a free-flyer robot, the manipulability for a fixed base;
    rank correlation ``rank_correlation``), so the singularity is physical.
    """

    n: int
    max_dev: Mapping[str, float]
    tolerance: Mapping[str, float]
    flagged: tuple[str, ...]
    collapse_together: bool
    rank_correlation: float | None
    partner: str = "s_min_G"

    def to_dict(self) -> dict[str, Json]:
        return {"n": self.n, "max_dev": {k: _num(v) for k, v in self.max_dev.items()},
                "tolerance": dict(self.tolerance), "flagged": list(self.flagged),
                "collapse_together": self.collapse_together, "rank_correlation": _finite_or_none(self.rank_correlation),
                "partner": self.partner}

    @classmethod
    def from_dict(cls, data: Any, where: str = "witness_check") -> WitnessSummary:
        d = _Doc(data, where)
        return cls(n=d.integer("n"), max_dev=d.number_map("max_dev"), tolerance=d.number_map("tolerance"),
                   flagged=d.texts("flagged"), collapse_together=d.flag("collapse_together"),
                   rank_correlation=d.opt_number("rank_correlation"), partner=d.opt_text("partner") or "s_min_G")


@dataclass(frozen=True)
class RunRecord:
    """One run (one log) of a check-in: who it is, where it came from and how it went.

    ``regime`` holds exactly the template's ``runs.regime_keys`` (``"unknown"`` where the log
    does not say, with a reason). ``status`` is ``ok``, ``damaged`` (computed from a log with
    damaged bytes: ``damage`` says where) or ``failed`` (nothing computed); ``reasons`` say why,
    and what an ok run's signals lack (holes, NaN logged, empty topics: said, not marked).
    ``identity`` says whether variant and seed came from the log's metadata or its file name.
    ``code_commit`` is the commit of the code that flew the run, as its metadata record's
    ``git_commit`` says (None when it does not): the history names it when a metric steps.
    """

    run: str
    variant: str
    seed: int | str | None
    regime: Mapping[str, str]
    params: Mapping[str, Json]
    mission_id: str | None
    log: str
    sha256: str | None
    status: RunStatus
    reasons: tuple[str, ...] = ()
    damage: tuple[DamageRecord, ...] = ()
    spec_notes: tuple[SpecNote, ...] = ()
    witness_check: WitnessSummary | None = None
    samples: int = 0
    identity: IdentitySource = "metadata"
    code_commit: str | None = None

    def to_dict(self) -> dict[str, Json]:
        return {"run": self.run, "variant": self.variant, "seed": self.seed, "regime": dict(self.regime),
                "params": dict(self.params), "mission_id": self.mission_id, "code_commit": self.code_commit,
                "log": self.log, "sha256": self.sha256,
                "status": self.status, "reasons": list(self.reasons), "damage": [d.to_dict() for d in self.damage],
                "spec_notes": [n.to_dict() for n in self.spec_notes],
                "witness_check": None if self.witness_check is None else self.witness_check.to_dict(),
                "samples": self.samples, "identity": self.identity}

    @classmethod
    def from_dict(cls, data: Any, where: str = "run") -> RunRecord:
        d = _Doc(data, where)
        wc = d.data.get("witness_check")
        return cls(run=d.text("run"), variant=d.text("variant"), seed=d.seed("seed"), regime=d.text_map("regime"),
                   params=d.mapping("params", {}), mission_id=d.opt_text("mission_id"), log=d.text("log"),
                   sha256=d.opt_text("sha256"), status=d.choice("status", RUN_STATUSES), reasons=d.texts("reasons", ()),
                   damage=tuple(DamageRecord.from_dict(x.data, x.where) for x in d.each("damage", ())),
                   spec_notes=tuple(SpecNote.from_dict(x.data, x.where) for x in d.each("spec_notes", ())),
                   witness_check=None if wc is None else WitnessSummary.from_dict(wc, f"{where}.witness_check"),
                   samples=d.integer("samples", 0), identity=d.choice("identity", ("metadata", "file name")),
                   code_commit=d.opt_text("code_commit"))


@dataclass(frozen=True)
class MetricRecord:
    """One number of one run: ``reducer`` with ``params`` over ``signal`` in ``window``.

    ``value`` is None when there is no finite value (``status`` says why: the run failed, the
    window is empty, every sample was non-finite). ``n`` samples were reduced, ``n_nonfinite``
    of them NaN or infinite. ``params`` are the reducer's parameters as used (e.g. the floor of
    ``frac_below``), so a number never depends on the template text to be understood.
    ``coverage`` is the fraction of the window's clock samples at which the signal had a value
    (None: not measured, a folder before version 4, or a window that selected nothing);
    ``min_coverage`` the threshold it was held to: below it the record is :attr:`low_coverage`.
    """

    run: str
    variant: str
    seed: int | str | None
    regime: Mapping[str, str]
    metric: str
    value: float | None
    unit: str
    reducer: str
    params: Mapping[str, Json]
    signal: str
    window: str | None
    n: int
    n_nonfinite: int
    status: str
    coverage: float | None = None
    min_coverage: float | None = None

    @property
    def low_coverage(self) -> bool:
        """Fewer of the window's clock samples had a value than the metric asks for."""
        return self.coverage is not None and self.min_coverage is not None and self.coverage < self.min_coverage

    @property
    def usable(self) -> bool:
        """A finite value that the numbers can use (a non-``ok`` status with a value still
        counts; the adjudicator's evidence lens flags the status)."""
        return self.value is not None and math.isfinite(self.value)

    def to_dict(self) -> dict[str, Json]:
        return {"run": self.run, "variant": self.variant, "seed": self.seed, "regime": dict(self.regime),
                "metric": self.metric, "value": _finite_or_none(self.value), "unit": self.unit, "reducer": self.reducer,
                "params": dict(self.params), "signal": self.signal, "window": self.window, "n": self.n,
                "n_nonfinite": self.n_nonfinite, "status": self.status, "coverage": _finite_or_none(self.coverage),
                "min_coverage": self.min_coverage}

    @classmethod
    def from_dict(cls, data: Any, where: str = "record") -> MetricRecord:
        d = _Doc(data, where)
        return cls(run=d.text("run"), variant=d.text("variant"), seed=d.seed("seed"), regime=d.text_map("regime"),
                   metric=d.text("metric"), value=d.opt_number("value"), unit=d.text("unit"), reducer=d.text("reducer"),
                   params=d.mapping("params", {}), signal=d.text("signal"), window=d.opt_text("window"), n=d.integer("n"),
                   n_nonfinite=d.integer("n_nonfinite"), status=d.text("status"), coverage=_fraction(d, "coverage"),
                   min_coverage=_fraction(d, "min_coverage"))


# --- the manifest --------------------------------------------------------------------

@dataclass(frozen=True)
class FileRef:
    """A file an output came from: its path as given and its sha256."""

    path: str
    sha256: str

    def to_dict(self) -> dict[str, Json]:
        return {"path": self.path, "sha256": self.sha256}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> FileRef:
        d = _Doc(data, where)
        return cls(path=d.text("path"), sha256=d.text("sha256"))


@dataclass(frozen=True)
class LogEntry:
    """One input log of a check-in, with its content hash."""

    path: str
    sha256: str | None
    run: str
    variant: str
    status: RunStatus

    def to_dict(self) -> dict[str, Json]:
        return {"path": self.path, "sha256": self.sha256, "run": self.run, "variant": self.variant, "status": self.status}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> LogEntry:
        d = _Doc(data, where)
        return cls(path=d.text("path"), sha256=d.opt_text("sha256"), run=d.text("run"), variant=d.text("variant"),
                   status=d.choice("status", RUN_STATUSES))


@dataclass(frozen=True)
class FigureRecord:
    """One overlay of a check-in: its files (relative to the check-in folder) and hashes. A
    figure only the report shows (a zoom, the first page's copy) has no PNG (``png`` None) and
    no page data (``data`` None: the page zooms itself); a check-in written before the page has
    no ``data`` either."""

    name: str
    png: str | None
    pdf: str
    title: str
    signal: str
    sha256_png: str | None
    sha256_pdf: str
    variants: tuple[str, ...]
    description: str = ""
    headline: bool = False
    zoom_of: str | None = None    # a zoom of this figure onto ``window``
    window: str | None = None     # the window it shades (a zoom: the window it shows)
    data: str | None = None       # the HTML page's data (:mod:`analysis.contract.traces`); None: none
    sha256_data: str | None = None

    def to_dict(self) -> dict[str, Json]:
        return {"name": self.name, "png": self.png, "pdf": self.pdf, "title": self.title, "signal": self.signal,
                "sha256_png": self.sha256_png, "sha256_pdf": self.sha256_pdf, "variants": list(self.variants),
                "description": self.description, "headline": self.headline, "zoom_of": self.zoom_of,
                "window": self.window, "data": self.data, "sha256_data": self.sha256_data}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> FigureRecord:
        d = _Doc(data, where)
        png, sha_png = d.opt_text("png"), d.opt_text("sha256_png")
        if (png is None) != (sha_png is None):
            raise ContractError(f"{where}: png and sha256_png go together")
        data, sha_data = d.opt_text("data"), d.opt_text("sha256_data")
        if (data is None) != (sha_data is None):
            raise ContractError(f"{where}: data and sha256_data go together")
        return cls(name=d.text("name"), png=png, pdf=d.text("pdf"), title=d.text("title"), signal=d.text("signal"),
                   sha256_png=sha_png, sha256_pdf=d.text("sha256_pdf"), variants=d.texts("variants"),
                   description=d.opt_text("description") or "", headline=d.flag("headline", False),
                   zoom_of=d.opt_text("zoom_of"), window=d.opt_text("window"), data=data, sha256_data=sha_data)


@dataclass(frozen=True)
class MetricInfo:
    """What the template says of a metric beyond its records: its description and which way
    is better (``lower`` / ``higher``, None when it does not say)."""

    name: str
    description: str = ""
    direction: str | None = None

    def to_dict(self) -> dict[str, Json]:
        return {"name": self.name, "description": self.description, "direction": self.direction}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> MetricInfo:
        d = _Doc(data, where)
        direction = d.opt_text("direction")
        if direction not in (None, "lower", "higher"):
            raise ContractError(f"{where}.direction: '{direction}' is not one of lower, higher")
        return cls(name=d.text("name"), description=d.opt_text("description") or "", direction=direction)


@dataclass(frozen=True)
class DistributionRecord:
    """One run's samples of one signal in one window, as quantiles (``distributions.json``).

    ``quantiles[i]`` is the sample quantile (linear interpolation, as the percentile reducers)
    at :data:`QUANTILE_LEVELS` ``[i]`` of the ``n`` finite samples (``n_nonfinite`` more were
    NaN or infinite); empty when there is no finite sample. The ECDF drawn from them is the
    run's distribution to within the levels' spacing, whatever the run's length.
    """

    run: str
    variant: str
    seed: int | str | None
    regime: Mapping[str, str]
    signal: str
    window: str
    unit: str
    n: int
    n_nonfinite: int
    quantiles: tuple[float, ...]

    def to_dict(self) -> dict[str, Json]:
        return {"run": self.run, "variant": self.variant, "seed": self.seed, "regime": dict(self.regime),
                "signal": self.signal, "window": self.window, "unit": self.unit, "n": self.n,
                "n_nonfinite": self.n_nonfinite, "quantiles": list(self.quantiles)}

    @classmethod
    def from_dict(cls, data: Any, where: str = "distribution", levels: int | None = None) -> DistributionRecord:
        d = _Doc(data, where)
        q = d.items("quantiles")
        # map over builtins, not a generator per value: a warm check-in of 180 runs reads ~270k
        if not {type(x) for x in q} <= {int, float} or not all(map(math.isfinite, q)):  # type(): a bool is no number
            raise ContractError(f"{where}.quantiles: expected finite numbers")
        if q and levels is not None and len(q) != levels:
            raise ContractError(f"{where}.quantiles: {len(q)} values for {levels} levels")
        if any(map(operator.gt, q, q[1:])):
            raise ContractError(f"{where}.quantiles: not in increasing order")
        return cls(run=d.text("run"), variant=d.text("variant"), seed=d.seed("seed"), regime=d.text_map("regime"),
                   signal=d.text("signal"), window=d.text("window"), unit=d.text("unit"), n=d.integer("n"),
                   n_nonfinite=d.integer("n_nonfinite"), quantiles=tuple(map(float, q)))


@dataclass(frozen=True)
class CacheUse:
    """How many runs came from the result cache and how many were computed."""

    runs_reused: int
    runs_computed: int


@dataclass(frozen=True)
class Manifest:
    """A check-in's provenance and index: inputs with hashes, figures, tool version, times.

    ``witness_check``: the template declares a witness check (so every run should carry one);
    ``robot`` is then the model's URDF it recomputed the witnesses with.
    ``problems``: one line per run that failed and per run whose metrics lost a window (it
    selected nothing); a check-in with problems is *partial*: the command line exits non-zero
    unless it was let through (``partial_accepted``), and its evidence never replaces the wiki's.
    """

    checkin_id: str
    experiment: str
    title: str
    incumbent: str
    regime_keys: tuple[str, ...]
    template: FileRef
    claims_file: FileRef | None
    logs: tuple[LogEntry, ...]
    figures: tuple[FigureRecord, ...]
    summary_metrics: tuple[str, ...]
    witness_check: bool
    date: str
    cache: CacheUse
    started: str
    finished: str
    tool_version: str
    git_commit: str
    problems: tuple[str, ...] = ()
    partial_accepted: bool = False
    robot: FileRef | None = None
    schema_version: int = SCHEMA_VERSION
    description: str = ""
    metrics: tuple[MetricInfo, ...] = ()

    def metric_info(self, name: str) -> MetricInfo:
        return next((m for m in self.metrics if m.name == name), MetricInfo(name))

    @property
    def partial(self) -> bool:
        return bool(self.problems)

    def to_dict(self) -> dict[str, Json]:
        return {"schema_version": self.schema_version, "checkin_id": self.checkin_id, "experiment": self.experiment,
                "title": self.title, "incumbent": self.incumbent, "regime_keys": list(self.regime_keys),
                "template": self.template.to_dict(),
                "claims_file": None if self.claims_file is None else self.claims_file.to_dict(),
                "logs": [x.to_dict() for x in self.logs], "figures": [f.to_dict() for f in self.figures],
                "summary_metrics": list(self.summary_metrics), "witness_check": self.witness_check,
                "date": self.date,
                "cache": {"runs_reused": self.cache.runs_reused, "runs_computed": self.cache.runs_computed},
                "started": self.started, "finished": self.finished, "tool_version": self.tool_version,
                "git_commit": self.git_commit, "problems": list(self.problems), "partial_accepted": self.partial_accepted,
                "robot": None if self.robot is None else self.robot.to_dict(), "description": self.description,
                "metrics": [m.to_dict() for m in self.metrics]}

    @classmethod
    def from_dict(cls, data: Any, where: str = "manifest") -> Manifest:
        d = _Doc(data, where)
        claims = d.data.get("claims_file")
        robot = d.data.get("robot")
        cache = _Doc(d.mapping("cache", {"runs_reused": 0, "runs_computed": 0}), f"{where}.cache")
        return cls(checkin_id=d.text("checkin_id"), experiment=d.text("experiment"), title=d.text("title"),
                   incumbent=d.text("incumbent"), regime_keys=d.texts("regime_keys"),
                   template=FileRef.from_dict(d.mapping("template"), f"{where}.template"),
                   claims_file=None if claims is None else FileRef.from_dict(claims, f"{where}.claims_file"),
                   logs=tuple(LogEntry.from_dict(x.data, x.where) for x in d.each("logs")),
                   figures=tuple(FigureRecord.from_dict(x.data, x.where) for x in d.each("figures")),
                   summary_metrics=d.texts("summary_metrics"), witness_check=d.flag("witness_check"),
                   date=d.text("date"),
                   cache=CacheUse(cache.integer("runs_reused"), cache.integer("runs_computed")), started=d.text("started"),
                   finished=d.text("finished"), tool_version=d.text("tool_version"), git_commit=d.text("git_commit"),
                   problems=d.texts("problems", ()), partial_accepted=d.flag("partial_accepted", False),
                   robot=None if robot is None else FileRef.from_dict(robot, f"{where}.robot"),
                   schema_version=d.integer("schema_version"), description=d.opt_text("description") or "",
                   metrics=tuple(MetricInfo.from_dict(x.data, x.where) for x in d.each("metrics", ())))


# --- verdicts ------------------------------------------------------------------------

Decision = Literal["ACCEPT", "REJECT", "INCONCLUSIVE"]
DECISIONS: tuple[Decision, ...] = ("ACCEPT", "REJECT", "INCONCLUSIVE")
LensStatus = Literal["pass", "fail", "inconclusive"]
LENS_STATUSES: tuple[LensStatus, ...] = ("pass", "fail", "inconclusive")
#: improved: the interval lies beyond the minimum effect; absent: wholly below it; uncertain:
#: it contains it; too_few_runs: fewer runs than a decision needs (one each: no interval);
#: missing: a side has no usable value.
ImprovementStatus = Literal["improved", "absent", "uncertain", "too_few_runs", "missing"]
IMPROVEMENT_STATUSES: tuple[ImprovementStatus, ...] = ("improved", "absent", "uncertain", "too_few_runs", "missing")


@dataclass(frozen=True)
class GateResult:
    """One gate of a claim on the worst in-regime run of the candidate."""

    metric: str
    op: str
    threshold: float | None
    value: float | None          # the worst in-regime run's value
    relative: float | None       # the factor for a relative gate
    incumbent: float | None      # the incumbent mean a relative gate scales
    passed: bool | None          # None: could not be evaluated
    reason: str

    def to_dict(self) -> dict[str, Json]:
        return {"metric": self.metric, "op": self.op, "threshold": _finite_or_none(self.threshold),
                "value": _finite_or_none(self.value), "relative": self.relative, "incumbent": _finite_or_none(self.incumbent),
                "passed": self.passed, "reason": self.reason}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> GateResult:
        d = _Doc(data, where)
        return cls(metric=d.text("metric"), op=d.text("op"), threshold=d.opt_number("threshold"), value=d.opt_number("value"),
                   relative=d.opt_number("relative"), incumbent=d.opt_number("incumbent"), passed=d.opt_flag("passed"),
                   reason=d.text("reason"))


@dataclass(frozen=True)
class ImprovementResult:
    """One claimed improvement: the candidate's mean against the incumbent's (> 0 is better),
    the interval of that improvement and how it was made (``method``: ``paired t`` or
    ``Welch t``; ``pairing`` says why), the runs per side, the minimum effect it is held to
    (in the metric's unit, and as written) and, undecided, the runs per side that would likely
    decide it. A version-3 record has none of the fields after ``reason``."""

    metric: str
    direction: str
    candidate: float | None
    incumbent: float | None
    improvement: float | None    # > 0 is better, in the metric's unit
    relative: float | None       # improvement / |incumbent|
    ci: tuple[float, float] | None
    status: ImprovementStatus
    reason: str
    method: str | None = None            # None: no interval (fewer than two runs a side)
    paired: bool | None = None
    pairing: str = ""
    n_candidate: int | None = None       # the runs each side's values rest on
    n_incumbent: int | None = None
    min_effect: float | None = None      # in the metric's unit
    min_effect_text: str = ""            # as the template wrote it: "5%", "0.002"
    confidence: float | None = None
    runs_needed: int | None = None       # per side, when undecided and the spread is known

    def to_dict(self) -> dict[str, Json]:
        return {"metric": self.metric, "direction": self.direction, "candidate": _finite_or_none(self.candidate),
                "incumbent": _finite_or_none(self.incumbent), "improvement": _finite_or_none(self.improvement),
                "relative": _finite_or_none(self.relative), "ci": None if self.ci is None else list(self.ci),
                "status": self.status, "reason": self.reason, "method": self.method, "paired": self.paired,
                "pairing": self.pairing, "n_candidate": self.n_candidate, "n_incumbent": self.n_incumbent,
                "min_effect": _finite_or_none(self.min_effect), "min_effect_text": self.min_effect_text,
                "confidence": self.confidence, "runs_needed": self.runs_needed}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> ImprovementResult:
        d = _Doc(data, where)
        ci = d.data.get("ci")
        if ci is not None and not (isinstance(ci, list) and len(ci) == 2 and all(isinstance(x, (int, float)) for x in ci)):
            raise ContractError(f"{where}.ci: expected [low, high], got {ci!r}")
        return cls(metric=d.text("metric"), direction=d.text("direction"), candidate=d.opt_number("candidate"),
                   incumbent=d.opt_number("incumbent"), improvement=d.opt_number("improvement"),
                   relative=d.opt_number("relative"), ci=None if ci is None else (float(ci[0]), float(ci[1])),
                   status=d.choice("status", IMPROVEMENT_STATUSES), reason=d.text("reason"),
                   method=d.opt_text("method"), paired=d.opt_flag("paired"), pairing=d.opt_text("pairing") or "",
                   n_candidate=d.opt_integer("n_candidate"), n_incumbent=d.opt_integer("n_incumbent"),
                   min_effect=d.opt_number("min_effect"), min_effect_text=d.opt_text("min_effect_text") or "",
                   confidence=d.opt_number("confidence"), runs_needed=d.opt_integer("runs_needed"))


@dataclass(frozen=True)
class Lens:
    """One way of looking at a claim (regime, performance, safety, evidence) and what it saw."""

    name: str
    status: LensStatus
    reasons: tuple[str, ...]

    def to_dict(self) -> dict[str, Json]:
        return {"name": self.name, "status": self.status, "reasons": list(self.reasons)}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Lens:
        d = _Doc(data, where)
        return cls(name=d.text("name"), status=d.choice("status", LENS_STATUSES), reasons=d.texts("reasons"))


@dataclass(frozen=True)
class ProxyView:
    """What the performance and safety lenses would say on a claim's variants flown in another
    regime than the claim's: shown beside the reason, never used to decide (a claim is judged
    in the regime it will fly in). Computed by the same rule functions as the verdict's own."""

    regime: Mapping[str, str]
    candidate_runs: tuple[str, ...]
    incumbent_runs: tuple[str, ...]
    lenses: tuple[Lens, ...]
    improvements: tuple[ImprovementResult, ...]
    gates: tuple[GateResult, ...]
    not_used: str                 # why it does not decide (the regimes)

    def lens(self, name: str) -> Lens:
        return next(lens for lens in self.lenses if lens.name == name)

    def to_dict(self) -> dict[str, Json]:
        return {"regime": dict(self.regime), "candidate_runs": list(self.candidate_runs),
                "incumbent_runs": list(self.incumbent_runs), "lenses": [x.to_dict() for x in self.lenses],
                "improvements": [i.to_dict() for i in self.improvements], "gates": [g.to_dict() for g in self.gates],
                "not_used": self.not_used}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> ProxyView:
        d = _Doc(data, where)
        return cls(regime=d.text_map("regime"), candidate_runs=d.texts("candidate_runs"),
                   incumbent_runs=d.texts("incumbent_runs"),
                   lenses=tuple(Lens.from_dict(x.data, x.where) for x in d.each("lenses")),
                   improvements=tuple(ImprovementResult.from_dict(x.data, x.where) for x in d.each("improvements")),
                   gates=tuple(GateResult.from_dict(x.data, x.where) for x in d.each("gates")), not_used=d.text("not_used"))


@dataclass(frozen=True)
class Verdict:
    """One claim's decision with everything that led to it: ``min_runs`` the runs per side it
    asked for, ``runs_needed`` the runs per side that would likely decide an undecided claim,
    ``proxy`` what its variants' runs in another regime show (not used to decide). A version-3
    verdict has none of the three."""

    claim_id: str
    verdict: Decision
    candidate: str
    incumbent: str
    regime: Mapping[str, str]
    reasons: tuple[str, ...]
    lenses: tuple[Lens, ...]
    gates: tuple[GateResult, ...]
    improvements: tuple[ImprovementResult, ...]
    candidate_runs: tuple[str, ...]
    incumbent_runs: tuple[str, ...]
    description: str = ""
    min_runs: int | None = None
    runs_needed: int | None = None
    proxy: ProxyView | None = None

    def lens(self, name: str) -> Lens:
        return next(lens for lens in self.lenses if lens.name == name)

    def to_dict(self) -> dict[str, Json]:
        return {"claim_id": self.claim_id, "verdict": self.verdict, "candidate": self.candidate,
                "incumbent": self.incumbent, "regime": dict(self.regime), "reasons": list(self.reasons),
                "lenses": [x.to_dict() for x in self.lenses], "gates": [g.to_dict() for g in self.gates],
                "improvements": [i.to_dict() for i in self.improvements], "candidate_runs": list(self.candidate_runs),
                "incumbent_runs": list(self.incumbent_runs), "description": self.description,
                "min_runs": self.min_runs, "runs_needed": self.runs_needed,
                "proxy": None if self.proxy is None else self.proxy.to_dict()}

    @classmethod
    def from_dict(cls, data: Any, where: str = "verdict") -> Verdict:
        d = _Doc(data, where)
        return cls(claim_id=d.text("claim_id"), verdict=d.choice("verdict", DECISIONS), candidate=d.text("candidate"),
                   incumbent=d.text("incumbent"), regime=d.text_map("regime"), reasons=d.texts("reasons"),
                   lenses=tuple(Lens.from_dict(x.data, x.where) for x in d.each("lenses")),
                   gates=tuple(GateResult.from_dict(x.data, x.where) for x in d.each("gates")),
                   improvements=tuple(ImprovementResult.from_dict(x.data, x.where) for x in d.each("improvements")),
                   candidate_runs=d.texts("candidate_runs"), incumbent_runs=d.texts("incumbent_runs"),
                   description=d.opt_text("description") or "", min_runs=d.opt_integer("min_runs"),
                   runs_needed=d.opt_integer("runs_needed"),
                   proxy=None if d.data.get("proxy") is None else ProxyView.from_dict(d.data["proxy"], f"{where}.proxy"))


@dataclass(frozen=True)
class Adjudication:
    """One adjudication of a check-in's claims: who judged, when, by which rule.

    ``id`` is unique per adjudication (time alone is not: two in one second happen), and is
    how the CLAIMS.md journal repair matches ledger entries. ``template_sha256`` is the hash of
    the template whose claims were decided (the check-in's own, or the one given), with
    ``claims_from`` and ``claims_sha256`` naming the file they were read from.
    """

    id: str
    time: str
    checkin_id: str
    experiment: str
    checkin: str
    template_sha256: str
    tool_version: str
    git_commit: str
    rule: str
    verdicts: tuple[Verdict, ...] = field(default=())
    claims_from: str = ""               # the file the claims were read from (a template, a claims file)
    claims_sha256: str | None = None    # the claims file's sha256, when they are in one

    def meta(self) -> dict[str, Json]:
        """Everything but the verdicts (the header of a ledger entry)."""
        return {"adjudication_id": self.id, "time": self.time, "checkin_id": self.checkin_id,
                "experiment": self.experiment, "checkin": self.checkin, "template_sha256": self.template_sha256,
                "tool_version": self.tool_version, "git_commit": self.git_commit, "rule": self.rule,
                "claims_from": self.claims_from, "claims_sha256": self.claims_sha256}

    def to_dict(self) -> dict[str, Json]:
        return {"schema_version": SCHEMA_VERSION, **self.meta(), "verdicts": [v.to_dict() for v in self.verdicts]}

    @classmethod
    def from_dict(cls, data: Any, where: str = "verdicts") -> Adjudication:
        d = _Doc(data, where)
        return cls(id=d.text("adjudication_id"), time=d.text("time"), checkin_id=d.text("checkin_id"),
                   experiment=d.text("experiment"), checkin=d.text("checkin"), template_sha256=d.text("template_sha256"),
                   tool_version=d.text("tool_version"), git_commit=d.text("git_commit"), rule=d.text("rule"),
                   verdicts=tuple(Verdict.from_dict(x.data, x.where) for x in d.each("verdicts")),
                   claims_from=d.opt_text("claims_from") or "", claims_sha256=d.opt_text("claims_sha256"))
