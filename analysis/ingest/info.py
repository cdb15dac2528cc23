"""``checkin info LOG...``: what is in each log (channels, rates, gaps, metadata, damage).

Text by default, ``--json`` for one object per file (a list when several). Unless
``--no-decode``, every chunk is read and every channel decoded, so ``decoded``/``error`` say
whether all its messages decode and ``damage`` is complete. A file that cannot be opened does
not stop the others: they are described first, then one error line names it (exit 2).
"""
from __future__ import annotations

import argparse
import sys
import warnings
from datetime import datetime, timezone
from typing import Any

import numpy as np
import orjson

from analysis.ingest.errors import IngestError
from analysis.ingest.log import Log, open_log

#: a gap is a period longer than this many median periods
GAP_FACTOR = 5.0


class InfoError(IngestError):
    """One or more logs given to ``checkin info`` could not be read."""


def gaps(times: np.ndarray, factor: float = GAP_FACTOR) -> dict[str, Any]:
    """Periods longer than ``factor`` x the median period: how many, the longest, where."""
    if len(times) < 3:
        return {"count": 0, "longest_s": None, "at_ns": None}
    d = np.diff(np.sort(times))
    med = float(np.median(d))
    if med <= 0:
        return {"count": 0, "longest_s": None, "at_ns": None}
    big = np.flatnonzero(d > factor * med)
    if not len(big):
        return {"count": 0, "longest_s": None, "at_ns": None}
    j = int(big[np.argmax(d[big])])
    return {"count": int(len(big)), "longest_s": float(d[j]) * 1e-9, "at_ns": int(np.sort(times)[j])}


def describe(log: Log, decode: bool = True) -> dict[str, Any]:
    """The JSON-ready description of one log."""
    if decode:
        log.check()
    chans = []
    decoded_n: dict[str, int] = {}
    for c in log.channels:
        entry: dict[str, Any] = {
            "topic": c.topic, "schema": c.schema_name, "schema_encoding": c.schema_encoding,
            "encoding": c.message_encoding, "count": c.count, "rate_hz": c.rate_hz,
            "first_ns": c.first_ns, "last_ns": c.last_ns, "gaps": gaps(log._times[c.id]),
            "decoded": None, "error": None,
        }
        try:
            dec = log.decoder(c.topic)
            entry["fast_path"] = bool(dec.fast)
            if decode:
                if c.topic not in decoded_n:  # channels sharing a topic decode together
                    decoded_n[c.topic] = len(log.arrays(c.topic)["log_time_ns"])
                n, want = decoded_n[c.topic], sum(x.count for x in log.channels if x.topic == c.topic)
                entry["decoded"] = n == want and not any(
                    d.kind == "chunk" and c.topic in d.topics for d in log.damage
                )
                if not entry["decoded"]:
                    entry["error"] = f"{want - n} of {want} messages of {c.topic} are in damaged chunks"
        except IngestError as err:
            entry["decoded"] = False
            entry["error"] = str(err)
        chans.append(entry)
    return {
        "path": str(log.path),
        "channels": chans,
        "metadata": log.metadata,
        "attachments": [
            {"name": a.name, "media_type": a.media_type, "log_time_ns": a.log_time_ns, "size": len(a.data)}
            for a in log.attachments
        ],
        "damage": [d.to_dict() for d in log.damage],
    }


def _t(ns: int | None) -> str:
    if ns is None:
        return "-"
    if ns > 10**17:  # wall-clock stamps: show them as UTC
        return datetime.fromtimestamp(ns / 1e9, timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
    return f"{ns / 1e9:.3f} s"


def _table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def render_text(d: dict[str, Any]) -> str:
    """The human-readable form of :func:`describe`'s output."""
    out = [f"{d['path']}"]
    rows = [["topic", "schema", "encoding", "count", "Hz", "start", "end", "gaps>5x", "decoded"]]
    for c in d["channels"]:
        g = c["gaps"]
        gap = "-" if not g["count"] else f"{g['count']} (max {g['longest_s']:.3g} s)"
        dec = {True: "yes", False: "NO", None: "-"}[c["decoded"]]
        rows.append([
            c["topic"], c["schema"], c["encoding"], str(c["count"]),
            f"{c['rate_hz']:.1f}" if c["rate_hz"] else "-", _t(c["first_ns"]), _t(c["last_ns"]), gap, dec,
        ])
    out.append(_table(rows))
    for c in d["channels"]:
        if c["error"]:
            out.append(f"  error: {c['error']}")
    out.append("metadata:" if d["metadata"] else "metadata: none")
    for name, kv in d["metadata"].items():
        out.append(f"  {name}:")
        for k, v in kv.items():
            v = v.replace("\n", "\\n")
            v = v if len(v) <= 100 else v[:97] + "..."
            out.append(f"    {k}: {v}")
    out.append("attachments:" if d["attachments"] else "attachments: none")
    for a in d["attachments"]:
        out.append(f"  {a['name']} ({a['media_type']}, {a['size']} bytes, log time {a['log_time_ns']})")
    out.append("damage:" if d["damage"] else "damage: none")
    for x in d["damage"]:
        lost = f"; lost {x['count']} messages" if x["count"] else ""
        topics = f" [{', '.join(x['topics'])}]" if x["topics"] else ""
        out.append(f"  {x['kind']} at byte {x['offset']}{topics}: {x['detail']}{lost}")
    return "\n".join(out)


def main(args: argparse.Namespace) -> int:
    """Handler of ``checkin info``: describe every log; raise one error naming the bad ones.

    Raises:
        InfoError: a log is missing or not an MCAP file (after the others were printed).
    """
    described: list[dict[str, Any]] = []
    failed: list[str] = []
    cache: Any = False if getattr(args, "no_cache", False) else getattr(args, "cache", None)
    for path in args.logs:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the damage is printed in full below
                described.append(describe(open_log(path, cache_dir=cache), decode=not args.no_decode))
        except IngestError as err:
            failed.append(str(err))
            if len(args.logs) > 1:
                print(f"checkin info: error: {err}", file=sys.stderr)
    if args.json:
        payload: Any = described if len(args.logs) > 1 else (described[0] if described else None)
        if payload is not None:
            sys.stdout.write(orjson.dumps(payload, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY).decode() + "\n")
    else:
        sys.stdout.write("\n\n".join(render_text(d) for d in described) + ("\n" if described else ""))
    if failed:
        raise InfoError(failed[0] if len(failed) == 1 else f"{len(failed)} logs could not be read: " + "; ".join(failed))
    return 0
