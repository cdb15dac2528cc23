"""What is in a log (channels, rates, gaps, metadata, damage, spec notes, the names and text
values a template must spell): :func:`describe` as a JSON-ready dict, :func:`render_text` as the
text ``checkin info`` prints.

With ``decode=True`` every channel is decoded in one pass over the chunks, then every chunk
not read by that pass is CRC-checked (and the data section's CRC), so ``decoded``/``error`` say
whether all its messages decode and ``damage`` is complete. Without it, nothing is decompressed
or compiled: channels, schemas and their sizes come from the file's structure alone.

From the decoded columns, each channel's ``values`` says what a template has to spell exactly:
the names a name array holds (``JointState.name``: the joints, in the order first seen) and the
distinct values of each text field with how often each occurs (the most frequent first, at
most :data:`TEXT_VALUES`; the rest counted).

Gaps are intervals longer than five typical periods (:mod:`analysis.ingest.timing`: the
time-weighted median interval, so a topic published by several broadcasters is not a gap per
cycle).
"""
from __future__ import annotations

from collections import Counter
from datetime import UTC, datetime
from typing import Any

import numpy as np

from analysis.ingest.decoders import Columns
from analysis.ingest.errors import IngestError
from analysis.ingest.log import Log
from analysis.ingest.timing import GAP_FACTOR, timing

#: a text field shows at most this many distinct values (with their counts; the rest are counted)
TEXT_VALUES = 12
#: a name array shows at most this many distinct names
NAMES_SHOWN = 64
#: values longer than this are shortened in the text output
SHORT = 100

__all__ = ["GAP_FACTOR", "NAMES_SHOWN", "TEXT_VALUES", "describe", "gaps", "render_text", "string_rows", "values_of"]


def gaps(times: np.ndarray, factor: float = GAP_FACTOR) -> dict[str, Any]:
    """Intervals longer than ``factor`` typical periods: how many, the longest, where, the period."""
    if len(times) < 3:  # (no interval to judge: a file of many one-message channels costs no numpy each)
        period = float(times[1] - times[0]) * 1e-9 if len(times) == 2 and times[1] > times[0] else None
        return {"count": 0, "longest_s": None, "at_ns": None, "period_s": period}
    return timing(times, factor).to_gaps_dict()


def string_rows(col: np.ndarray) -> list[tuple[str, ...]] | None:
    """Per-message names of a column of string sequences (2-D object, or ragged), else None."""
    if col.dtype != object or not len(col):
        return None
    if col.ndim == 2:
        return [tuple(r) for r in col.tolist()] if all(isinstance(x, str) for x in col[0]) else None
    if col.ndim != 1:
        return None
    rows = []
    for x in col.tolist():
        if not isinstance(x, (list, tuple, np.ndarray)) or not all(isinstance(e, str) for e in x):
            return None
        rows.append(tuple(x))
    return rows


def _names(rows: list[tuple[str, ...]]) -> dict[str, Any]:
    """The distinct names of a name array, in first-seen order (each message's list counted once)."""
    layouts = list(dict.fromkeys(rows))
    names = list(dict.fromkeys(n for layout in layouts for n in layout))
    return {"distinct": len(names), "names": names[:NAMES_SHOWN], "layouts": len(layouts)}


def _text(col: np.ndarray) -> dict[str, Any]:
    counts = Counter(col.tolist())
    return {"distinct": len(counts), "values": [[v, n] for v, n in counts.most_common(TEXT_VALUES)]}


def values_of(cols: Columns) -> dict[str, dict[str, Any]]:
    """The name arrays and text fields of one channel's columns: ``{field: {"kind": "names" |
    "text", ...}}`` (see the module docstring)."""
    out: dict[str, dict[str, Any]] = {}
    for key, col in cols.items():
        if col.dtype != object or not len(col):  # (numbers: nothing to spell)
            continue
        if col.ndim == 1 and all(isinstance(x, str) for x in col[:64]) and all(isinstance(x, str) for x in col):
            out[key] = {"kind": "text", **_text(col)}
        elif (rows := string_rows(col)) is not None and any(rows):
            out[key] = {"kind": "names", **_names(rows)}
    return out


def describe(log: Log, decode: bool = True) -> dict[str, Any]:
    """The JSON-ready description of one log (see the module docstring)."""
    topics = list(dict.fromkeys(c.topic for c in log.channels))
    decoded: dict[str, Columns | IngestError] = {}
    fast: dict[str, bool] = {}
    if decode:
        decodable = []
        for topic in topics:
            try:
                fast[topic] = bool(log.decoder(topic).fast)
                decodable.append(topic)
            except IngestError as err:
                decoded[topic] = err
        decoded.update(log.read_each(decodable))
        log.check()
    want: dict[str, int] = {}
    for c in log.channels:
        want[c.topic] = want.get(c.topic, 0) + c.count
    lossy = {t for d in log.damage if d.kind in ("chunk", "message") for t in d.topics}
    values: dict[str, dict[str, dict[str, Any]]] = {}
    chans = []
    for c in log.channels:
        entry: dict[str, Any] = {
            "id": c.id, "topic": c.topic, "schema": c.schema_name, "schema_encoding": c.schema_encoding,
            "schema_id": c.schema_id, "encoding": c.message_encoding, "metadata": c.metadata, "count": c.count,
            "rate_hz": c.rate_hz, "first_ns": c.first_ns, "last_ns": c.last_ns,
            "gaps": gaps(log.channel_log_times(c.id)), "decoded": None, "error": None,
        }
        if c.topic in fast:
            entry["fast_path"] = fast[c.topic]
        got = decoded.get(c.topic)
        if isinstance(got, IngestError):
            entry["decoded"], entry["error"] = False, str(got)
        elif got is not None:
            n = len(got["log_time_ns"])
            entry["decoded"] = n == want[c.topic] and c.topic not in lossy
            if not entry["decoded"]:
                entry["error"] = f"{want[c.topic] - n} of {want[c.topic]} messages of {c.topic} are damaged"
            if c.topic not in values:
                values[c.topic] = values_of(got)
            entry["values"] = values[c.topic]
        chans.append(entry)
    return {
        "path": str(log.path),
        "profile": log.profile,
        "channels": chans,
        "schemas": [{"id": s.id, "name": s.name, "encoding": s.encoding, "size": len(s.data)} for s in log.schemas],
        "metadata": log.metadata,
        "attachments": [
            {"name": a.name, "media_type": a.media_type, "log_time_ns": a.log_time_ns,
             "create_time_ns": a.create_time_ns, "size": len(a.data)}
            for a in log.attachments
        ],
        "damage": [d.to_dict() for d in log.damage],
        "spec_notes": [n.to_dict() for n in log.spec_notes],
    }


def _t(ns: int | None) -> str:
    if ns is None:
        return "-"
    if ns > 10**17:  # wall-clock stamps: show them as UTC
        return datetime.fromtimestamp(ns / 1e9, UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
    return f"{ns / 1e9:.3f} s"


def _table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows)


def _short(v: str, limit: int = SHORT) -> str:
    """One line: control characters escaped, long values shortened."""
    v = v if v.isprintable() else "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in v)
    return v if len(v) <= limit else v[:limit - 3] + "..."


def _quoted(v: str) -> str:
    return '"' + _short(v, 60).replace('"', '\\"') + '"'


def _value_lines(d: dict[str, Any]) -> list[str]:
    out: list[str] = []
    shown: set[str] = set()
    for c in d["channels"]:
        if not c.get("values") or c["topic"] in shown:
            continue
        shown.add(c["topic"])
        for key, v in c["values"].items():
            if v["kind"] == "names":
                more = f" (+{v['distinct'] - len(v['names'])} more)" if v["distinct"] > len(v["names"]) else ""
                layouts = f"; {v['layouts']} different lists" if v["layouts"] > 1 else ""
                out.append(f"  {_short(c['topic'])} {_short(key)}: {v['distinct']} names{layouts}: "
                           + ", ".join(_short(n, 60) for n in v["names"]) + more)
            else:
                rest = v["distinct"] - len(v["values"])
                more = f" (+{rest} more distinct)" if rest > 0 else ""
                out.append(f"  {_short(c['topic'])} {_short(key)}: text, {v['distinct']} distinct: "
                           + ", ".join(f"{_quoted(s)} x{n}" for s, n in v["values"]) + more)
    return out


def render_text(d: dict[str, Any]) -> str:
    """The human-readable form of :func:`describe`'s output."""
    out = [f"{d['path']}"]
    rows = [["topic", "schema", "encoding", "count", "Hz", "start", "end", "gaps>5x", "decoded"]]
    for c in d["channels"]:
        g = c["gaps"]
        gap = "-" if not g["count"] else f"{g['count']} (max {g['longest_s']:.3g} s)"
        dec = {True: "yes", False: "NO", None: "-"}[c["decoded"]]
        rows.append([
            _short(c["topic"]), _short(c["schema"]), _short(c["encoding"]), str(c["count"]),
            f"{c['rate_hz']:.1f}" if c["rate_hz"] else "-", _t(c["first_ns"]), _t(c["last_ns"]), gap, dec,
        ])
    out.append(_table(rows))
    for c in d["channels"]:
        if c["error"]:
            out.append(f"  error: {_short(c['error'], 400)}")
    names_and_text = _value_lines(d)
    if names_and_text:
        out.append("names and text values (what a template spells exactly):")
        out.extend(names_and_text)
    with_meta = [c for c in d["channels"] if c["metadata"]]
    if with_meta:
        out.append("channel metadata:")
        for c in with_meta:
            out.append(f"  {_short(c['topic'])} (channel {c['id']}):")
            out.extend(f"    {_short(k)}: {_short(v)}" for k, v in c["metadata"].items())
    out.append("metadata:" if d["metadata"] else "metadata: none")
    for name, kv in d["metadata"].items():
        out.append(f"  {_short(name)}:")
        out.extend(f"    {_short(k)}: {_short(v)}" for k, v in kv.items())
    out.append("attachments:" if d["attachments"] else "attachments: none")
    for a in d["attachments"]:
        out.append(f"  {_short(a['name'])} ({_short(a['media_type'])}, {a['size']} bytes, log time {a['log_time_ns']}, "
                   f"created {a['create_time_ns']})")
    out.append("spec notes:" if d["spec_notes"] else "spec notes: none")
    for n in d["spec_notes"]:
        at = f" at byte {n['offset']}" if n["offset"] is not None else ""
        out.append(f"  {n['kind']}{at}: {n['detail']}")
    out.append("damage:" if d["damage"] else "damage: none")
    for x in d["damage"]:
        lost = f"; lost {x['count']} messages" if x["count"] else ""
        topics = f" [{', '.join(_short(t) for t in x['topics'])}]" if x["topics"] else ""
        out.append(f"  {x['kind']} at byte {x['offset']}{topics}: {x['detail']}{lost}")
    return "\n".join(out)
