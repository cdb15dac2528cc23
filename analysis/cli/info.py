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
from typing import Any, Literal

import orjson

from analysis.fsutil import fs_text, texts
from analysis.ingest import IngestError, open_log
from analysis.ingest.info import describe, render_text


class InfoError(IngestError):
    """One or more logs given to ``checkin info`` could not be read."""


def main(args: argparse.Namespace) -> int:
    """Handler of ``checkin info``: describe every log; raise one error naming the bad ones.

    Raises:
        InfoError: a log is missing or not an MCAP file (after the others were printed).
    """
    described: list[dict[str, Any]] = []
    failed: list[str] = []
    cache: str | Literal[False] | None = False if getattr(args, "no_cache", False) else getattr(args, "cache", None)
    for path in args.logs:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the damage is printed in full below
                described.append(texts(describe(open_log(path, cache_dir=cache), decode=not args.no_decode)))  # any file name
        except IngestError as err:
            failed.append(str(err))
            if len(args.logs) > 1:
                print(f"checkin info: error: {fs_text(str(err))}", file=sys.stderr)
    if args.json:
        payload: Any = described if len(args.logs) > 1 else (described[0] if described else None)
        if payload is not None:
            sys.stdout.write(orjson.dumps(payload, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY).decode() + "\n")
    else:
        sys.stdout.write("\n\n".join(render_text(d) for d in described) + ("\n" if described else ""))
    if failed:
        raise InfoError(failed[0] if len(failed) == 1 else f"{len(failed)} logs could not be read: " + "; ".join(failed))
    return 0
