"""Where every number and figure came from: hashes, tool version, git commit, time."""
from __future__ import annotations

import functools
import hashlib
import os
import subprocess
from datetime import UTC, datetime
from pathlib import Path

from analysis._version import __version__

#: The repository this package lives in (the folder holding pyproject.toml).
REPO_ROOT = Path(__file__).resolve().parent.parent


def sha256_file(path: str | os.PathLike, bufsize: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes, read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(bufsize):
            h.update(block)
    return h.hexdigest()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def tool_version() -> str:
    return __version__


@functools.cache
def _commit_at(folder: Path) -> str | None:
    """The commit checked out in the git repository holding ``folder`` (``+dirty`` when its
    tracked files have edits); None outside a repository or without git."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True, timeout=10)
        if sha.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=folder, capture_output=True, text=True, timeout=10)
        return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def tool_checkout() -> Path | None:
    """The tool's own git checkout when it runs from one (an editable or source install), else
    None (an installed wheel: its folder holds no pyproject.toml)."""
    return REPO_ROOT if (REPO_ROOT / "pyproject.toml").is_file() and (REPO_ROOT / ".git").exists() else None


def tool_commit() -> str:
    """The commit of the code that runs: the tool's own checkout's (``+dirty`` with edits) when it
    runs from one, else ``"unknown"`` (an installed wheel; ``tool_version`` names it). What a
    simulator writes into its logs' metadata: the code that flew the run."""
    checkout = tool_checkout()
    found = _commit_at(checkout) if checkout is not None else None
    return found or "unknown"


def git_commit(project: str | os.PathLike | None = None) -> str:
    """The commit an output is traceable to.

    With ``project``: the project folder's git commit (``+dirty`` with edits) when the project is
    a git repository, which holds the team's templates, configuration and wiki; else
    :func:`tool_commit`. Every output of a check-in names its project's commit: pass the
    project root (``Project.root``), or use the commit the check-in recorded
    (``Manifest.git_commit``) for what renders one check-in.

    Without ``project``: :func:`tool_commit`, never the current folder's repository (a command
    run from another checkout would name that one).
    """
    if project is None:
        return tool_commit()
    folder = Path(project)
    found = _commit_at(folder.absolute()) if folder.is_dir() else None
    return found or tool_commit()


def now_iso() -> str:
    """The current time, UTC, ISO 8601 with seconds."""
    return datetime.now(UTC).replace(microsecond=0).isoformat()


def stamp(commit: str) -> dict[str, str]:
    """The provenance fields every output carries besides its input hashes, naming ``commit``
    (:func:`git_commit` of the project, or the check-in's recorded one)."""
    return {"tool_version": tool_version(), "git_commit": commit, "time": now_iso()}
