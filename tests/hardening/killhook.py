"""SIGKILL this process right after its N-th filesystem mutation (imported by faultkit's boot).

``BREVE_KILL_AFTER=N`` counts every call in this process that changes the file tree
(``os.replace``, ``os.rename``, ``os.unlink``/``os.remove``, ``os.rmdir``, ``os.mkdir``,
``shutil.rmtree``, opening a file for writing) and kills the process with SIGKILL right
after the N-th one returns, so every state between two mutations is visited by some N.
``N = 0`` only counts: at exit the count goes to ``BREVE_KILL_COUNT_FILE``.

Timed kills (faultkit.run_killed) land anywhere; these land exactly on the boundaries where a
half-done multi-file update would show.
"""
from __future__ import annotations

import atexit
import builtins
import io
import os
import shutil
import signal

_count = 0
_after = 0
_trace: list[str] | None = None


def _tick(what: str = "") -> None:
    global _count
    _count += 1
    if _trace is not None:
        _trace.append(f"{_count} {what}")
    if _after and _count >= _after:
        os.kill(os.getpid(), signal.SIGKILL)


def _wrap(fn):
    def wrapper(*args, **kwargs):
        result = fn(*args, **kwargs)
        _tick(f"{fn.__name__} {args[:2]}")
        return result
    wrapper.__wrapped__ = fn
    return wrapper


def _writing(mode: str) -> bool:
    return any(c in mode for c in "wax+")


def _wrap_open(fn):
    def wrapper(file, mode="r", *args, **kwargs):
        result = fn(file, mode, *args, **kwargs)
        if isinstance(file, (str, bytes, os.PathLike)) and _writing(mode):
            _tick(f"open {file} {mode}")
        return result
    return wrapper


def _wrap_os_open(fn):
    def wrapper(path, flags, *args, **kwargs):
        result = fn(path, flags, *args, **kwargs)
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC):
            _tick(f"os.open {path}")
        return result
    return wrapper


def install() -> None:
    global _after
    _after = int(os.environ.get("BREVE_KILL_AFTER", "0") or 0)
    for name in ("replace", "rename", "unlink", "remove", "rmdir", "mkdir"):
        setattr(os, name, _wrap(getattr(os, name)))
    shutil.rmtree = _wrap(shutil.rmtree)
    builtins.open = io.open = _wrap_open(builtins.open)
    os.open = _wrap_os_open(os.open)
    global _trace
    if os.environ.get("BREVE_KILL_TRACE"):
        _trace = []
    count_file = os.environ.get("BREVE_KILL_COUNT_FILE")
    if count_file:
        atexit.register(lambda: _write_count(count_file))


def _write_count(path: str) -> None:
    with io.FileIO(path, "w") as fh:  # FileIO is not wrapped: this write is not counted
        fh.write(str(_count).encode())
    if _trace is not None:
        with io.FileIO(path + ".trace", "w") as fh:
            fh.write("\n".join(_trace).encode())
