"""Writing files so that nothing already written is lost.

- :func:`atomic_write_bytes` / :func:`atomic_write_text`: write to a temp file in the same
  folder, fsync, then ``os.replace``: readers see the old complete file or the new one.
- :func:`replace_dir`: swap a whole folder in (Linux ``renameat2(RENAME_EXCHANGE)``), so the
  destination is never missing, not even for an instant.
- :func:`file_lock`: an advisory ``flock`` on a side file, for outputs shared by processes.
- :func:`append_locked`: append-only ledgers (CLAIMS.md, claims.jsonl) under the lock; the
  whole ledger is rewritten atomically with the old bytes kept as a prefix, so a crash
  mid-write leaves the old ledger intact.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from analysis.errors import CheckinError


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()
#: modes for outputs created through temp files (mkstemp/mkdtemp make them private)
FILE_MODE = 0o666 & ~_UMASK
DIR_MODE = 0o777 & ~_UMASK


class OutputError(CheckinError):
    """An output could not be written (unwritable folder, full disk, lock held)."""


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + fsync + rename).

    Raises:
        OutputError: the folder cannot be created or written, or the disk is full; the
            previous file at ``path``, if any, is left untouched.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputError(f"{path}: cannot write here: {err.strerror or err}") from err
    try:
        os.fchmod(fd, FILE_MODE)  # mkstemp makes 0600; outputs are ordinary files
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        what = "disk full" if err.errno == errno.ENOSPC else (err.strerror or str(err))
        raise OutputError(f"{path}: write failed ({what}); the previous version is kept") from err
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically. See :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
#: errno values saying "this kernel or filesystem cannot exchange": fall back to two renames
_NO_EXCHANGE = {errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP}


def _exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` in one step; False when the system cannot.

    Raises:
        OSError: the exchange is supported but failed (e.g. permissions).
    """
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in _NO_EXCHANGE:
        return False
    raise OSError(err, os.strerror(err), str(b))


def replace_dir(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Move the folder ``src`` to ``dst``, replacing the folder there as one step.

    With an existing ``dst`` the two are exchanged atomically (``renameat2`` with
    ``RENAME_EXCHANGE``) and the old folder, now at ``src``, is removed: a reader, or a crash
    at any instant, sees the old complete folder or the new one, never no folder. Where the
    exchange is unsupported, the old folder is first renamed aside (``.<name>.old-<pid>``), a
    window of microseconds in which ``dst`` is missing. A crash before the clean-up leaves
    the old folder under a hidden name; callers holding the folder's lock may remove such
    leftovers.

    Raises:
        OutputError: ``dst`` is a file or a symlink, or the rename fails; the previous
            version of ``dst`` is kept.
    """
    src, dst = Path(src), Path(dst)
    try:
        if dst.is_symlink() or (dst.exists() and not dst.is_dir()):
            raise OutputError(f"{dst}: exists and is not a folder; refusing to replace it")
        if not dst.exists():
            os.replace(src, dst)
        elif _exchange(src, dst):
            shutil.rmtree(src, ignore_errors=True)
        else:
            old = dst.with_name(f".{dst.name}.old-{os.getpid()}")
            os.replace(dst, old)
            os.replace(src, dst)
            shutil.rmtree(old, ignore_errors=True)
    except OSError as err:
        raise OutputError(f"{dst}: cannot move the new folder in: {err.strerror or err}; the previous version is kept") from err
    return dst


@contextlib.contextmanager
def file_lock(path: str | os.PathLike, timeout_s: float = 600.0) -> Iterator[Path]:
    """Hold an exclusive advisory lock on ``path`` (created if missing).

    Waits up to ``timeout_s`` for another holder, then fails clearly.

    Raises:
        OutputError: the lock could not be taken in time or the file cannot be created.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise OutputError(f"{path}: cannot create lock file: {err.strerror or err}") from err
    deadline = time.monotonic() + timeout_s
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise OutputError(
                        f"{path}: another check-in holds this lock; gave up after {timeout_s:.0f} s"
                    ) from None
                time.sleep(0.05)
        yield path
    finally:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def append_locked(path: str | os.PathLike, text: str) -> Path:
    """Append ``text`` to the ledger at ``path``; earlier bytes are never rewritten.

    The ledger is locked (``<path>.lock``), its current bytes read, and the old bytes plus
    ``text`` written atomically, so a crash leaves either the old or the new ledger.
    """
    path = Path(path)
    with file_lock(path.with_name(path.name + ".lock")):
        old = path.read_bytes() if path.exists() else b""
        if old and not old.endswith(b"\n"):
            old += b"\n"
        atomic_write_bytes(path, old + text.encode("utf-8"))
    return path
