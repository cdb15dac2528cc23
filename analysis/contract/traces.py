"""A figure's data for the HTML page: every variant's band on one time grid (``figures/<name>.json``).

The Orchestrator draws each overlay of a check-in from the runs' envelopes (thinned in the
per-run workers); beside its PNG and PDF it writes this record, made from the same envelopes
by the same function (:func:`analysis.plots.envelope.aggregate`), so the page shows what the
PDF shows and can be rebuilt from the check-in folder alone (``checkin report --html``). Every
variant of a figure is on one grid of :attr:`FigureTraces.cells` cells from ``t0`` to ``t1``
(about a pixel column each at screen width): per cell its median line over its runs, the band
from the lowest to the highest value any run reached and which run reached each extreme.

The arrays are stored as base64 of little-endian float32 (``mid``, ``lo``, ``hi``; NaN: a gap)
and int16 (``lo_run``, ``hi_run``: an index into ``runs``, -1 for a gap): a screen needs no
more than 7 digits, and the page embeds the same strings without decoding them. Every length
is checked against ``cells`` and every index against ``runs`` when the file is read.
"""
from __future__ import annotations

import base64
import binascii
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from analysis.contract.folder import read_json
from analysis.contract.records import SCHEMA_VERSION, ContractError, Json, _Doc

#: Cells of a figure's grid on the page (a full-width plot's pixel columns, about).
PAGE_CELLS = 1000
#: Most cells and bands a figure file may declare (a file can be hostile: bounded before use).
MAX_CELLS = 20_000
MAX_BANDS = 10_000
#: How a figure's variants are drawn (the template's ``seeds``): one band per variant, or a line per run.
SEED_MODES = ("band", "lines")


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode()


def _array(d: _Doc, key: str, dtype: str, n: int) -> np.ndarray:
    text = d.text(key)
    width = np.dtype(dtype).itemsize
    if len(text) != 4 * -(-n * width // 3):  # the padded base64 length of n items, checked before decoding
        raise ContractError(f"{d.where}.{key}: expected {n} values ({dtype}) as base64")
    try:
        return np.frombuffer(base64.b64decode(text, validate=True), dtype=dtype)
    except (binascii.Error, ValueError) as err:
        raise ContractError(f"{d.where}.{key}: not base64 ({err})") from None


@dataclass(frozen=True)
class TraceBand:
    """One band of a figure: a variant's runs (``runs``, their ``seeds``), or one run of it
    when the figure draws a line per run. Arrays of length ``cells``."""

    variant: str
    runs: tuple[str, ...]
    seeds: tuple[str, ...]
    mid: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    lo_run: np.ndarray
    hi_run: np.ndarray

    def to_dict(self) -> dict[str, Json]:
        return {"variant": self.variant, "runs": list(self.runs), "seeds": list(self.seeds),
                "mid": _b64(self.mid, "<f4"), "lo": _b64(self.lo, "<f4"), "hi": _b64(self.hi, "<f4"),
                "lo_run": _b64(self.lo_run, "<i2"), "hi_run": _b64(self.hi_run, "<i2")}

    @classmethod
    def from_dict(cls, data: Any, where: str, cells: int) -> TraceBand:
        d = _Doc(data, where)
        runs, seeds = d.texts("runs"), d.texts("seeds")
        if len(seeds) != len(runs) or not runs:
            raise ContractError(f"{where}: runs and seeds: expected one seed per run, at least one run")
        arrays = {k: _array(d, k, "<f4", cells) for k in ("mid", "lo", "hi")}
        which = {k: _array(d, k, "<i2", cells) for k in ("lo_run", "hi_run")}
        for k, a in which.items():
            if a.size and (a.min() < -1 or a.max() >= len(runs)):
                raise ContractError(f"{where}.{k}: a run index outside 0..{len(runs) - 1}")
        return cls(variant=d.text("variant"), runs=runs, seeds=seeds, **arrays, **which)


@dataclass(frozen=True)
class FigureTraces:
    """One overlay's data for the page: what it draws (signal, labels, scale), the window it
    shades (``spans`` in seconds), its reference lines (``hlines``: level, label) and its bands
    on ``cells`` cells from ``t0`` to ``t1`` (cell i's centre: t0 + (i + 0.5)(t1 - t0)/cells).
    ``thinned``: some run had more samples than its envelope keeps (the page says so)."""

    name: str
    title: str
    signal: str
    ylabel: str
    xlabel: str
    yscale: str
    window: str | None
    spans: tuple[tuple[float, float], ...]
    hlines: tuple[tuple[float, str], ...]
    seeds: str
    t0: float
    t1: float
    cells: int
    thinned: bool
    bands: tuple[TraceBand, ...]
    schema_version: int = SCHEMA_VERSION

    @property
    def t_s(self) -> np.ndarray:
        """The cell centres."""
        step = (self.t1 - self.t0) / self.cells if self.cells else 0.0
        return self.t0 + (np.arange(self.cells) + 0.5) * step

    def to_dict(self) -> dict[str, Json]:
        return {"schema_version": self.schema_version, "name": self.name, "title": self.title, "signal": self.signal,
                "ylabel": self.ylabel, "xlabel": self.xlabel, "yscale": self.yscale, "window": self.window,
                "spans": [list(s) for s in self.spans], "hlines": [{"y": y, "label": label} for y, label in self.hlines],
                "seeds": self.seeds, "t0": self.t0, "t1": self.t1, "cells": self.cells, "thinned": self.thinned,
                "bands": [b.to_dict() for b in self.bands]}

    @classmethod
    def from_dict(cls, data: Any, where: str) -> FigureTraces:
        d = _Doc(data, where)
        version = d.integer("schema_version")
        if version != SCHEMA_VERSION:
            raise ContractError(f"{where}: figure data schema version {version}; this tool reads {SCHEMA_VERSION}: "
                                "run the check-in again")
        cells = d.integer("cells")
        if not 0 <= cells <= MAX_CELLS:
            raise ContractError(f"{where}.cells: {cells} is outside 0..{MAX_CELLS}")
        bands = d.items("bands")
        if len(bands) > MAX_BANDS:
            raise ContractError(f"{where}.bands: {len(bands)} bands, more than {MAX_BANDS}")
        spans = []
        for i, pair in enumerate(d.items("spans")):
            if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(x, (int, float)) and
                                                                       not isinstance(x, bool) for x in pair):
                raise ContractError(f"{where}.spans[{i}]: expected [start, end] in seconds")
            spans.append((float(pair[0]), float(pair[1])))
        hlines = tuple((x.number("y"), x.text("label")) for x in d.each("hlines"))
        seeds = d.choice("seeds", SEED_MODES)
        return cls(name=d.text("name"), title=d.text("title"), signal=d.text("signal"), ylabel=d.text("ylabel"),
                   xlabel=d.text("xlabel"), yscale=d.choice("yscale", ("linear", "log")), window=d.opt_text("window"),
                   spans=tuple(spans), hlines=hlines, seeds=seeds, t0=d.number("t0"), t1=d.number("t1"), cells=cells,
                   thinned=d.flag("thinned"),
                   bands=tuple(TraceBand.from_dict(b, f"{where}.bands[{i}]", cells) for i, b in enumerate(bands)),
                   schema_version=version)


def traces_document(traces: FigureTraces) -> bytes:
    """What ``figures/<name>.json`` holds."""
    return json.dumps(traces.to_dict(), separators=(",", ":")).encode()


def load_traces(path: Path) -> FigureTraces:
    """A figure's data file.

    Raises:
        ContractError: missing, unreadable, not JSON, or not this record.
    """
    return FigureTraces.from_dict(read_json(path, "a figure's data for the HTML page"), str(path))


def seeds_text(seeds: Sequence[int | str | None]) -> tuple[str, ...]:
    """Seeds as the page prints them (a run without one: ``?``)."""
    return tuple("?" if s is None else str(s) for s in seeds)
