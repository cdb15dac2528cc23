"""``checkin info LOG...``: what is in each log (channels, rates, gaps, names and text values,
metadata, damage).

Text by default, ``--json`` for one object per file (a list when several). A folder stands for
the MCAP files in it. Unless ``--no-decode``, every channel is decoded and every chunk read, so
``decoded``/``error`` say whether all its messages decode and ``damage`` is complete. A file that
cannot be opened does not stop the others: they are described, one line names each file refused,
and the exit code is 1 (done, but incomplete); when no file could be described it is one error
line and exit 2.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from typing import Any, Literal

import orjson

from analysis.cli import EXIT_INCOMPLETE, EXIT_OK
from analysis.cli.logpaths import log_paths
from analysis.fsutil import fs_text, texts
from analysis.ingest import IngestError, open_log
from analysis.ingest.info import describe, render_text


class InfoError(IngestError):
    """No log given to ``checkin info`` could be read."""


def main(args: argparse.Namespace) -> int:
    """Handler of ``checkin info``: describe every log; name the ones refused.

    Returns:
        0 when every log was described, 1 when some were and others were refused.

    Raises:
        InfoError: no log could be described (one line naming the file, or how many and the first).
    """
    paths, failed = log_paths(args.logs)
    described: list[dict[str, Any]] = []
    cache: str | Literal[False] | None = False if getattr(args, "no_cache", False) else getattr(args, "cache", None)
    for path in paths:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the damage is printed in full below
                described.append(texts(describe(open_log(path, cache_dir=cache), decode=not args.no_decode)))  # any file name
        except IngestError as err:
            failed.append(str(err))
    if not described:
        raise InfoError(failed[0] if len(failed) == 1 else f"none of {len(failed)} logs could be read: {failed[0]}; ...")
    several = len(paths) > 1 or len(args.logs) > 1
    if args.json:
        payload: Any = described if several else described[0]
        sys.stdout.write(orjson.dumps(payload, option=orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY).decode() + "\n")
    else:
        sys.stdout.write("\n\n".join(render_text(d) for d in described) + "\n")
    for why in failed:
        print(f"checkin info: error: {fs_text(why)}", file=sys.stderr)  # (a name's bytes as \\xNN)
    return EXIT_INCOMPLETE if failed else EXIT_OK
