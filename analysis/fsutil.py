"""Writing files so that nothing already written is lost.

- :func:`atomic_write_bytes` / :func:`atomic_write_text`: write to a temp file in the same
  folder, fsync, then ``os.replace``: readers see the old complete file or the new one;
  :func:`atomic_write_checked` runs a check on the temp file first (a file that fails it never
  replaces anything).
- :func:`replace_dir`: swap a whole folder in (Linux ``renameat2(RENAME_EXCHANGE)``), so the
  destination is never missing, not even for an instant.
- :func:`atomic_write_many`: several files, all staged and synced before any is renamed in,
  so a full disk changes none of them; :func:`append_locked_many` for twin ledgers.
- :func:`confined`: a target resolved through symlinks must stay inside its root.
- :func:`clear_stale_temps`: under a lock, remove the temp files a killed writer left.
- :func:`file_lock`: an advisory ``flock`` on a side file, for outputs shared by processes;
  :func:`try_lock` takes one only if free (sweeping what a killed writer left).
- :func:`append_locked`: append-only ledgers (CLAIMS.md, claims.jsonl) under the lock; the
  whole ledger is rewritten atomically with the old bytes kept as a prefix, so a crash
  mid-write leaves the old ledger intact.
- :func:`fs_text` and :func:`texts`: a file name as text every output can hold. Linux allows
  any bytes but ``/`` and NUL in a name; Python keeps those that are not UTF-8 as lone
  surrogates, which no JSON, Parquet, DuckDB or UTF-8 file can carry. They are written as
  ``\\xNN`` escapes of the raw bytes (``low\\xffonset.mcap``), so the name stays readable and
  its bytes recoverable.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import glob
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import fields, is_dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

from analysis.errors import CheckinError


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()
#: modes for outputs created through temp files (mkstemp/mkdtemp make them private)
FILE_MODE = 0o666 & ~_UMASK
DIR_MODE = 0o777 & ~_UMASK


T = TypeVar("T")


def is_text(value: str) -> bool:
    """``value`` holds no lone surrogate (a byte of a file name that is not UTF-8)."""
    if value.isascii():
        return True
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def fs_text(value: str | os.PathLike[str]) -> str:
    """A file system name (or any text holding one) as valid UTF-8 text: bytes that are not
    UTF-8 (lone surrogates U+DC80..U+DCFF, Python's ``surrogateescape``) become ``\\xNN``
    escapes of those bytes, any other lone surrogate ``\\uNNNN``."""
    raw = os.fspath(value)
    if is_text(raw):
        return raw
    return _SURROGATE.sub(_escaped, raw)


_SURROGATE = re.compile("[\ud800-\udfff]")


def _escaped(m: re.Match[str]) -> str:
    code = ord(m.group())
    return f"\\x{code - 0xDC00:02x}" if 0xDC80 <= code <= 0xDCFF else f"\\u{code:04x}"


def texts(obj: T) -> T:
    """``obj`` with every string in it passed through :func:`fs_text`: strings, tuples, lists,
    dicts (keys too) and frozen dataclasses, rebuilt only where something changed."""
    return _texts(obj)


def _texts(obj: Any) -> Any:
    if isinstance(obj, str):
        return fs_text(obj)
    if isinstance(obj, tuple | list):
        new = [_texts(x) for x in obj]
        return obj if all(a is b for a, b in zip(new, obj, strict=True)) else type(obj)(new)
    if isinstance(obj, dict):
        items = [(_texts(k), _texts(v)) for k, v in obj.items()]
        return obj if all(a is k and b is v for (a, b), (k, v) in zip(items, obj.items(), strict=True)) else dict(items)
    if is_dataclass(obj) and not isinstance(obj, type):
        changes = {}
        for f in fields(obj):
            value = getattr(obj, f.name)
            new = _texts(value)
            if new is not value:
                changes[f.name] = new
        return replace(obj, **changes) if changes else obj
    return obj


class OutputError(CheckinError):
    """An output could not be written (unwritable folder, full disk, lock held)."""


def _why(err: OSError) -> str:
    """A short reason a user can act on."""
    if err.errno == errno.ENOSPC:
        return "disk full"
    if err.errno in (errno.ENOTDIR, errno.EEXIST):
        return f"a file is in the way where a folder is needed ({err.strerror})"
    if err.errno == errno.EISDIR:
        return "a folder is in the way where a file is needed"
    return err.strerror or str(err)


def _stage_file(path: Path, data: bytes) -> str:
    """Write ``data`` to a synced temp file beside ``path``; returns the temp path.

    Raises:
        OutputError: the folder cannot be created or written, or the disk is full (no
            temp file is left behind).
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputError(f"{path}: cannot write here: {_why(err)}") from err
    try:
        os.fchmod(fd, FILE_MODE)  # mkstemp makes 0600; outputs are ordinary files
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise OutputError(f"{path}: write failed ({_why(err)}); the previous version is kept") from err
    return tmp


def _move_in(tmp: str, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise OutputError(f"{path}: write failed ({_why(err)}); the previous version is kept") from err


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + fsync + rename).

    Raises:
        OutputError: the folder cannot be created or written, or the disk is full; the
            previous file at ``path``, if any, is left untouched.
    """
    path = Path(path)
    _move_in(_stage_file(path, data), path)
    return path


def atomic_write_checked(path: str | os.PathLike, data: bytes, check: Callable[[Path], None]) -> Path:
    """Write ``data`` to ``path`` atomically, once ``check(staged)`` accepts the staged temp file.

    The check reads the file exactly as it will be at ``path`` (same folder, same bytes); when it
    raises, the temp file is removed and its error propagates: ``path`` is left untouched.

    Raises:
        OutputError: as :func:`atomic_write_bytes`; anything ``check`` raises.
    """
    path = Path(path)
    tmp = _stage_file(path, data)
    try:
        check(Path(tmp))
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _move_in(tmp, path)
    return path


def atomic_write_many(files: Mapping[Path, bytes]) -> list[Path]:
    """Write several files so that a full disk changes none of them.

    Every file is first written and synced to a temp file beside its target; only when all
    of them are on disk are they renamed into place. A write error (disk full, a folder
    that is a file, a size limit) therefore leaves every target as it was. A crash during
    the renames leaves each target whole, old or new.

    Raises:
        OutputError: a file could not be staged (nothing replaced, no temp file left) or
            renamed (the message says which targets were already replaced).
    """
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in files.items():
            staged.append((_stage_file(Path(path), data), Path(path)))
    except OutputError:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise
    done: list[Path] = []
    for i, (tmp, path) in enumerate(staged):
        try:
            _move_in(tmp, path)
        except OutputError as err:
            for rest, _ in staged[i + 1:]:
                with contextlib.suppress(OSError):
                    os.unlink(rest)
            raise OutputError(f"{err} ({len(done)} of {len(staged)} files of this update were already replaced)") from err
        done.append(path)
    return done


def clear_stale_temps(path: str | os.PathLike) -> list[Path]:
    """Remove the temp files (``.<name>.XXXX.tmp``) a killed writer left beside ``path``.

    Only safe while holding the lock every writer of ``path`` takes (a live writer's temp
    file looks the same); the ledgers, the wiki and the report folder have such locks.
    """
    path = Path(path)
    removed = []
    for p in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        with contextlib.suppress(OSError):
            if p.is_file() and not p.is_symlink():
                p.unlink()
                removed.append(p)
    return removed


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically. See :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def confined(root: str | os.PathLike, target: str | os.PathLike, what: str = "output") -> Path:
    """``target`` resolved through every symlink, required to stay inside ``root``.

    ``root`` itself may be a symlink (outputs on another disk): it is resolved once, and
    everything below it must resolve below that. A symlink further down that leaves it (a
    day folder or a reports folder pointing elsewhere) is refused before anything is written.

    Raises:
        OutputError: ``target`` resolves outside ``root``.
    """
    real_root = Path(root).resolve()
    resolved = Path(target).resolve()
    if resolved != real_root and real_root not in resolved.parents:
        raise OutputError(f"{target}: {what} resolves to {resolved}, outside {root}; refusing to write there "
                          "(a symlink below the output folder leaves it)")
    return resolved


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
        raise OutputError(f"{path}: cannot create lock file: {_why(err)}") from err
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


@contextlib.contextmanager
def try_lock(path: str | os.PathLike) -> Iterator[bool]:
    """Take the advisory lock on ``path`` if nobody holds it: yields True while held, False when
    another process holds it (or the lock file cannot be opened). For sweeping what a killed
    writer left: its folders are only removed while their writer's lock is ours."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield False
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            yield False
            return
        try:
            yield True
        finally:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def _ledger_bytes(path: Path, text: str) -> bytes:
    """The ledger's current bytes (newline-terminated) followed by ``text``."""
    try:
        old = path.read_bytes() if path.exists() else b""
    except OSError as err:
        raise OutputError(f"{path}: cannot read the ledger: {_why(err)}") from err
    if old and not old.endswith(b"\n"):
        old += b"\n"
    return old + text.encode("utf-8")


def append_locked(path: str | os.PathLike, text: str) -> Path:
    """Append ``text`` to the ledger at ``path``; earlier bytes are never rewritten.

    The ledger is locked (``<path>.lock``), its current bytes read, and the old bytes plus
    ``text`` written atomically, so a crash leaves either the old or the new ledger.

    Raises:
        OutputError: the ledger cannot be read, locked or written (it is left as it was).
    """
    path = Path(path)
    with file_lock(path.with_name(path.name + ".lock")):
        clear_stale_temps(path)
        atomic_write_bytes(path, _ledger_bytes(path, text))
    return path


def append_locked_many(appends: Mapping[Path, str], also: Mapping[Path, bytes] | None = None) -> list[Path]:
    """Append to several ledgers (and write ``also``) as one update: see :func:`atomic_write_many`.

    Each ledger is locked (``<path>.lock``, taken in sorted order so two updates cannot
    deadlock) and keeps its old bytes as a prefix; the files are renamed in the order of
    ``appends`` then ``also`` (a crash between two renames leaves the earlier ones new). A full disk leaves every ledger and every
    file of ``also`` as it was, so twin ledgers (CLAIMS.md and claims.jsonl) never disagree
    because one of them could not be written.

    Raises:
        OutputError: as :func:`atomic_write_many`, or a ledger cannot be read or locked.
    """
    ledgers = sorted(Path(p) for p in appends)
    texts = {Path(p): t for p, t in appends.items()}
    with contextlib.ExitStack() as stack:
        for path in ledgers:
            stack.enter_context(file_lock(path.with_name(path.name + ".lock")))
            clear_stale_temps(path)
        # renamed in the caller's order: a crash between two renames leaves the first ones new
        files: dict[Path, bytes] = {path: _ledger_bytes(path, text) for path, text in texts.items()}
        files.update({Path(p): data for p, data in (also or {}).items()})
        return atomic_write_many(files)
