"""Finding a check-in's logs and fingerprinting them.

:func:`find_logs` lists the MCAP files of a folder (or a glob) and says what it skipped (FIFOs,
folders, broken links); :func:`fingerprint` checks each file's magic before reading it whole
(an 8 GiB sparse file that is not MCAP costs 8 bytes, not a full hash), then takes its real
sha256 (what the result cache and the manifest name; never a quick stand-in), and sets apart
the logs that cannot be checked in (unreadable, not MCAP) to fail alone. :func:`dedupe` keeps
one of several byte-identical copies: the same content is one run, not extra evidence.
"""
from __future__ import annotations

import glob as globmod
import os
import stat
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from analysis.fsutil import fs_text
from analysis.ingest import IngestError, check_magic
from analysis.provenance import sha256_file


@dataclass(frozen=True)
class Found:
    """The logs of a folder or glob, sorted, and one line per entry skipped."""

    logs: tuple[Path, ...]
    skipped: tuple[str, ...]


@dataclass(frozen=True)
class LogFile:
    """One log to check in: its path, its sha256 (None when unreadable) and, when it cannot be
    checked in, why (it is then checked in as a failed run)."""

    path: Path
    sha256: str | None
    problem: str | None = None


def _kind(path: Path) -> str | None:
    """Why ``path`` is not a regular file to read (None when it is one)."""
    try:
        st = os.stat(path)
    except OSError as err:
        return "a broken or looping symlink" if path.is_symlink() else f"not readable ({err.strerror or err})"
    if stat.S_ISREG(st.st_mode):
        return None
    if stat.S_ISDIR(st.st_mode):
        return "a folder"
    if stat.S_ISFIFO(st.st_mode):
        return "a FIFO"
    return "not a regular file"


def find_logs(path: str | Path, pattern: str) -> Found:
    """The files of folder ``path`` matching ``pattern`` (or of the glob ``path``), sorted."""
    p = Path(path)
    candidates = sorted(p.glob(pattern)) if p.is_dir() else sorted(Path(q) for q in globmod.glob(str(p)))
    logs, skipped = [], []
    for c in candidates:
        why = _kind(c)
        if why is None:
            logs.append(c)
        else:
            skipped.append(f"{c}: skipped, {why}")
    return Found(tuple(logs), tuple(skipped))


def fingerprint(path: Path) -> LogFile:
    """``path``'s magic checked, then its sha256; a file that cannot be read or is not MCAP is
    returned with its problem (never raised), so it fails alone."""
    try:
        check_magic(path)
    except IngestError as err:
        return LogFile(path, None, str(err))
    try:
        return LogFile(path, sha256_file(path))
    except OSError as err:
        return LogFile(path, None, f"{path}: cannot read: {err.strerror or err}")


def fingerprint_all(paths: Sequence[Path], threads: int | None = None) -> list[LogFile]:
    """:func:`fingerprint` of every path, in order, hashed by a few threads (hashlib releases
    the GIL on large blocks: hashing is bound by the disk and the cores, not by Python)."""
    n = max(1, min(len(paths), threads or min(4, os.cpu_count() or 1)))
    if n == 1:
        return [fingerprint(p) for p in paths]
    with ThreadPoolExecutor(n) as pool:
        return list(pool.map(fingerprint, paths))


def dedupe(logs: Sequence[LogFile]) -> tuple[list[LogFile], list[str]]:
    """``logs`` with every byte-identical copy after the first dropped, and one line per copy.

    A name holding bytes that are not UTF-8 is written as text with ``\\xNN`` escapes
    (:func:`analysis.fsutil.fs_text`); a second file whose name reads as the same text (a name
    holding those four characters literally) is skipped too, so each run names one file."""
    seen: dict[str, Path] = {}
    names: dict[str, Path] = {}
    kept, said = [], []
    for log in logs:
        if log.sha256 is not None and log.sha256 in seen:
            said.append(f"{log.path}: skipped, byte-identical to {seen[log.sha256]} (sha256 {log.sha256[:12]}): "
                        "the same log counts as one run")
            continue
        text = fs_text(log.path)
        if text in names:
            said.append(f"{text}: skipped, its name reads as the same text as {fs_text(names[text])}'s (one holds "
                        "bytes that are not UTF-8, written as \\x escapes): rename one")
            continue
        names[text] = log.path
        if log.sha256 is not None:
            seen[log.sha256] = log.path
        kept.append(log)
    return kept, said
