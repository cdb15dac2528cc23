"""Helpers for the fault tests: run a stage in a killable subprocess, snapshot and check trees.

A stage runs as ``python -c <analysis.cli.main>`` in its own session (process group), so a
SIGKILL to the group takes the stage down with every child it started (pool workers,
latexmk, pdflatex): the closest a test gets to the machine losing power mid-write.

Checking a tree after a kill never trusts the tool's own readers alone: completeness is
judged from the raw bytes (a PDF ends with ``%%EOF``, a PNG with its ``IEND`` chunk, a
Parquet file with ``PAR1``; JSON parses with the standard library; a report.tex ends with
``\\end{document}``), and whole files are compared byte for byte with the snapshots taken
before and after a complete run of the same stage.
"""
from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
PYTHON = sys.executable

#: the stage runs the real CLI; the kill hook (killhook.py) is installed only when asked
_BOOT = (
    "import os, sys\n"
    "if os.environ.get('BREVE_KILL_AFTER'):\n"
    "    sys.path.insert(0, os.environ['BREVE_KILLHOOK_DIR'])\n"
    "    import killhook; killhook.install()\n"
    "from analysis.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


@dataclass
class Outcome:
    rc: int | None          # None: killed by the test
    stdout: str
    stderr: str
    seconds: float


def _env(extra: Mapping[str, str] | None) -> dict[str, str]:
    # this checkout's package first: a shared venv may have another worktree installed
    path = os.pathsep.join(p for p in (str(HERE.parents[1]), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1", "PYTHONPATH": path}
    env.pop("BREVE_KILL_AFTER", None)
    env.update(extra or {})
    return env


def popen(args: Sequence[str], *, cwd: Path, env: Mapping[str, str] | None = None, **kw) -> subprocess.Popen:
    """Start ``checkin <args>`` in a new session (its own process group)."""
    return subprocess.Popen([PYTHON, "-c", _BOOT, *map(str, args)], cwd=cwd, env=_env(env),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, **kw)


def run(args: Sequence[str], *, cwd: Path, env: Mapping[str, str] | None = None, timeout: float = 300, **kw) -> Outcome:
    """Run ``checkin <args>`` to completion."""
    t0 = time.monotonic()
    p = popen(args, cwd=cwd, env=env, **kw)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_group(p)
        raise
    return Outcome(p.returncode, out, err, time.monotonic() - t0)


def kill_group(p: subprocess.Popen) -> None:
    """SIGKILL the stage's whole process group and reap it."""
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    p.communicate()


def run_killed(args: Sequence[str], delay_s: float, *, cwd: Path, env: Mapping[str, str] | None = None) -> Outcome:
    """Start ``checkin <args>`` and SIGKILL its process group after ``delay_s`` seconds.

    Returns the outcome; ``rc`` is None when the kill landed, else the stage had finished.
    """
    t0 = time.monotonic()
    p = popen(args, cwd=cwd, env=env)
    try:
        p.wait(timeout=delay_s)
    except subprocess.TimeoutExpired:
        kill_group(p)
        return Outcome(None, "", "", time.monotonic() - t0)
    out, err = p.communicate()
    # the leader may have ended while a child lingers: take the group down anyway
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    return Outcome(p.returncode, out, err, time.monotonic() - t0)


# --- trees ----------------------------------------------------------------------------

def is_hidden(rel: Path) -> bool:
    """Temp files, staging folders, locks: any path component starting with a dot."""
    return any(part.startswith(".") for part in rel.parts)


def snapshot(root: Path) -> dict[str, bytes]:
    """Every regular file under ``root`` that is not hidden, relative path -> bytes."""
    out: dict[str, bytes] = {}
    for dirpath, _dirnames, filenames in os.walk(root):
        for name in filenames:
            p = Path(dirpath) / name
            rel = p.relative_to(root)
            if not is_hidden(rel) and not p.is_symlink():
                out[str(rel)] = p.read_bytes()
    return out


def listing(root: Path) -> set[str]:
    """Every path under ``root`` (files, folders, symlinks, hidden or not)."""
    out = set()
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            out.add(str((Path(dirpath) / name).relative_to(root)))
    return out


def hidden_leftovers(root: Path) -> list[str]:
    return sorted(p for p in listing(root) if is_hidden(Path(p)) and not p.endswith(".lock"))


def png_complete(data: bytes) -> bool:
    """PNG signature, and the last chunk is IEND with a correct CRC."""
    if not data.startswith(b"\x89PNG\r\n\x1a\n") or len(data) < 20:
        return False
    length, kind = struct.unpack(">I4s", data[-12:-4])
    crc = struct.unpack(">I", data[-4:])[0]
    return length == 0 and kind == b"IEND" and crc == zlib.crc32(b"IEND")


def pdf_complete(data: bytes) -> bool:
    return data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")


def _json_ok(data: bytes) -> bool:
    try:
        json.loads(data)
        return True
    except ValueError:
        return False


def _jsonl_ok(data: bytes) -> bool:
    if data and not data.endswith(b"\n"):
        return False
    return all(_json_ok(line) for line in data.splitlines())


def _parquet_ok(data: bytes) -> bool:
    import io

    import pyarrow.parquet as pq

    if not (data.startswith(b"PAR1") and data.endswith(b"PAR1")):
        return False
    try:
        pq.read_table(io.BytesIO(data))
        return True
    except Exception:  # noqa: BLE001 - any failure to read is "not complete"
        return False


def _tex_ok(data: bytes) -> bool:
    return data.rstrip().endswith(b"\\end{document}")


def _html_ok(data: bytes) -> bool:
    """A page the publish stage wrote whole (it ends its document)."""
    return data.rstrip().endswith(b"</html>")


COMPLETE = {".png": png_complete, ".pdf": pdf_complete, ".json": _json_ok, ".jsonl": _jsonl_ok,
            ".parquet": _parquet_ok, ".tex": _tex_ok, ".html": _html_ok}


def incomplete_files(files: Mapping[str, bytes]) -> list[str]:
    """Files whose bytes are not a complete file of their kind."""
    bad = []
    for rel, data in files.items():
        check = COMPLETE.get(Path(rel).suffix)
        if check is not None and not check(data):
            bad.append(rel)
        elif check is None and rel.endswith((".md", ".csv", ".yaml")) and data and not data.endswith(b"\n"):
            bad.append(rel)
    return bad
