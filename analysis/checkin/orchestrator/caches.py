"""The Orchestrator's caches, keyed by content and by what the work reads.

- results: one run's :class:`~analysis.checkin.runwork.RunResult`, keyed by the log's sha256,
  the robot model's URDF sha256 (when the template recomputes witnesses), the template's run sections (:meth:`~analysis.schema.template.Template.run_sections`: the
  parsed signals, windows, metrics, witnesses, alignment, run identity keys and figure signals,
  not the file's bytes, so editing a claim, a title or a comment reuses every run), the tool
  version, :data:`~analysis.checkin.runwork.WORK_VERSION` and the decoder.
- figures: the overlays drawn from a set of cached results (:data:`FIGURES_VERSION`), keyed by
  the template's figure sections, every run's result key and the names the figures print.

Every entry is written atomically; a missing, corrupt or foreign entry is ignored (the work is
done again) and nothing is evicted.
"""
from __future__ import annotations

import base64
import binascii
import contextlib
import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import replace
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from analysis.checkin.orchestrator.overlays import zoomed
from analysis.checkin.runwork import WORK_VERSION, RunResult
from analysis.contract.layout import figures_cache, results_cache
from analysis.contract.records import ContractError, FigureRecord
from analysis.errors import CheckinError
from analysis.fsutil import OutputError, atomic_write_bytes, atomic_write_text
from analysis.plots.envelope import Envelope
from analysis.provenance import sha256_bytes, tool_version
from analysis.schema.template import Template

#: numpy scalars written as the numbers they are
_NUMPY = orjson.OPT_SERIALIZE_NUMPY

#: Bump when the figures drawn from the same results change: it keys the figure cache.
FIGURES_VERSION = "11"  # 6: the page data beside each overlay; 7: reference lines in grey, not a palette colour;
# 8: reference lines beneath the variants in their own patterns (plots.reference), no grey variant; 9: the runs a
# variant said once in the legend's title, the first page's legend beside its axes; 10: its entries closer; 11: two
# variants that shortened alike in a legend shortened apart (plots.text.short_names)


def _digest(parts: object) -> str:
    return sha256_bytes(json.dumps(parts, sort_keys=True, default=str).encode())[:40]


def run_key_base(template: Template, decoder: str, robot_sha256: str | None = None) -> str:
    """What every run's result depends on besides its log (see the module docstring): computed
    once per check-in; ``robot_sha256``: the URDF of a template that recomputes witnesses."""
    return _digest([template.run_sections(), tool_version(), WORK_VERSION, decoder, robot_sha256])


def result_key(log_sha256: str, base: str) -> str:
    """One run's result key: its log's sha256 and the check-in's :func:`run_key_base`."""
    return _digest([log_sha256, base])


def _packed(result: RunResult, key: str) -> bytes:
    """The cache entry of ``result``: JSON, with the traces' float64 arrays as base64 (exact,
    NaN and inf kept, and a fraction of the time to parse that lists of numbers take)."""
    def b64(a: np.ndarray) -> str:
        return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode()

    data = {**replace(result, series={}).to_dict(), "key": key}  # the traces go as base64 below, not as lists
    data["series"] = {k: {"t_s": b64(e.t_s), "y": b64(e.y), "lo": b64(e.lo), "hi": b64(e.hi)}
                      for k, e in result.series.items()}
    return orjson.dumps(data, option=_NUMPY)


class _PackedSeries(Mapping[str, Envelope]):
    """A cached run's traces, decoded from base64 when a figure is drawn from them: a check-in
    whose figures come from the figure cache never decodes them (0.1 s of a 0.8 s warm
    check-in at 180 runs). The shape is checked when the entry is read, so a malformed entry is
    a miss; text that is not base64 is found when decoded, and is then one clear error."""

    def __init__(self, packed: Any, where: Path) -> None:
        if not isinstance(packed, dict):
            raise ValueError("series: not a mapping")
        for name, parts in packed.items():
            if not (isinstance(parts, dict) and all(isinstance(parts.get(k), str) for k in _PARTS)):
                raise ValueError(f"series {name!r}: malformed")
            if len({_b64_len(parts[k]) for k in _PARTS}) != 1 or _b64_len(parts["y"]) % 8:
                raise ValueError(f"series {name!r}: arrays of different lengths")
        self._packed: dict[str, dict[str, str]] = packed
        self._where = where
        self._decoded: dict[str, Envelope] = {}

    def __getitem__(self, name: str) -> Envelope:
        if name not in self._decoded:
            try:
                arrays = [np.frombuffer(base64.b64decode(self._packed[name][k], validate=True), dtype="<f8")
                          for k in _PARTS]
            except (binascii.Error, ValueError) as err:
                raise CacheEntryError(f"{self._where}: damaged result cache entry (trace {name!r}: {err}); "
                                      "delete it, or run with --no-cache") from err
            self._decoded[name] = Envelope(*arrays)
        return self._decoded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._packed)

    def __len__(self) -> int:
        return len(self._packed)


_PARTS = ("t_s", "y", "lo", "hi")


def _b64_len(text: str) -> int:
    """The byte length ``text`` decodes to (padded base64, as :func:`_packed` writes it)."""
    return len(text) // 4 * 3 - text[-2:].count("=") if text else 0


class CacheEntryError(CheckinError):
    """A result cache entry that read as whole turned out damaged when its traces were decoded."""


def _unpacked(raw: bytes, key: str, where: Path) -> RunResult | None:
    data = orjson.loads(raw)
    if not isinstance(data, dict) or data.get("key") != key:
        return None
    series = _PackedSeries(data.pop("series"), where)
    return replace(RunResult.from_dict({**data, "series": {}}), series=series)


class ResultCache:
    """Per-run results under ``<cache>/results/<key>.json`` (None: no cache)."""

    def __init__(self, cache: Path | None) -> None:
        self.root = None if cache is None else results_cache(cache)

    def get(self, key: str) -> RunResult | None:
        if self.root is None:
            return None
        try:
            entry = self.root / f"{key}.json"
            return _unpacked(entry.read_bytes(), key, entry)
        except (OSError, ValueError, KeyError, TypeError, AttributeError, binascii.Error, ContractError):
            return None  # missing, half-written or from another version: recompute

    def put(self, key: str, result: RunResult) -> None:
        """Keep ``result`` unless the run failed (a failure is retried next time)."""
        if self.root is None or result.run.status == "failed":
            return
        with contextlib.suppress(OutputError):
            atomic_write_bytes(self.root / f"{key}.json", _packed(result, key))


def figures_key(template: Template, results: Sequence[RunResult], keys: dict[str, str]) -> str:
    """What the overlays are drawn from: the template's figure sections, each run's result key
    with the names and regime the figures print, the figures zoomed for the claims, the versions
    of this tool and matplotlib."""
    runs = [[keys.get(r.run.log), r.run.run, r.run.variant, r.run.regime, r.run.status] for r in results]
    return _digest([FIGURES_VERSION, tool_version(), version("matplotlib"), template.figure_sections(), zoomed(template),
                    runs])


Draw = Callable[[Path], list[FigureRecord]]


def figures_cached(draw: Draw, folder: Path, cache: Path | None, key: str) -> list[FigureRecord]:
    """``draw(folder)``, or a byte copy of the same figures drawn by an earlier check-in.

    Drawing is the slowest step of a check-in whose runs are all cached (PNG and PDF of every
    overlay); the figure bytes are deterministic, so a rerun over unchanged inputs copies them
    from ``<cache>/figures/<key>/``. A damaged or partial entry is drawn again.
    """
    if cache is None:
        return draw(folder)
    entry = figures_cache(cache) / key
    try:
        listed = [FigureRecord.from_dict(x, f"{entry}/figures.json") for x in json.loads((entry / "figures.json").read_text())]
        copies: dict[Path, bytes] = {}
        for fig in listed:
            for rel, want in ((fig.png, fig.sha256_png), (fig.pdf, fig.sha256_pdf), (fig.data, fig.sha256_data)):
                if rel is None:
                    continue
                data = (entry / Path(rel).name).read_bytes()
                if sha256_bytes(data) != want:
                    raise ValueError(f"{entry}: {rel} does not match its hash")
                copies[folder / Path(rel).name] = data
    except (OSError, ValueError, TypeError, ContractError):
        figures = draw(folder)
        with contextlib.suppress(OutputError, OSError):
            for fig in figures:
                for rel in (r for r in (fig.png, fig.pdf, fig.data) if r is not None):
                    atomic_write_bytes(entry / Path(rel).name, (folder / Path(rel).name).read_bytes())
            atomic_write_text(entry / "figures.json", json.dumps([f.to_dict() for f in figures]))  # last: marks it whole
        return figures
    for path, data in copies.items():
        atomic_write_bytes(path, data)
    return listed
