"""The logs a command is given: files as they are, a folder as the MCAP files in it."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

#: the files of a folder argument that are taken as logs
FOLDER_GLOB = "*.mcap"


def log_paths(args: Sequence[str]) -> tuple[list[Path], list[str]]:
    """Each argument as a path; a folder contributes its ``*.mcap`` files (sorted).

    Returns:
        ``(paths, problems)``: the paths in order, and one line per folder that holds no MCAP
        file (a file argument is left for the reader to judge).
    """
    paths: list[Path] = []
    problems: list[str] = []
    for arg in args:
        p = Path(arg)
        if p.is_dir():
            found = sorted(q for q in p.glob(FOLDER_GLOB) if not q.is_dir())
            if not found:
                problems.append(f"{p}: a folder with no MCAP file ({FOLDER_GLOB}) in it")
            paths.extend(found)
        else:
            paths.append(p)
    return paths, problems
