"""The project: the folder a team works in, where check-ins, caches, the wiki and ledgers go.

Found the way git or DVC find their root: ``--project DIR`` when given; else the nearest folder
holding a ``.checkin/`` folder, looking up from the template's folder (a template of the user's)
and then from the current folder; else the current folder. The first check-in creates
``<project>/.checkin/`` (it holds the caches), so later commands run from anywhere inside the
project find it. Relative paths of a template (``runs.path``, ``outputs.root``) are taken from
the project root; nothing is ever written where the tool is installed.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from analysis.resources import is_shipped

#: The folder that marks a project's root (and holds its caches).
MARKER = ".checkin"


@dataclass(frozen=True)
class Project:
    """A project root and where its parts are."""

    root: Path

    def resolve(self, path: str | os.PathLike[str]) -> Path:
        """``path`` as is when absolute, else inside the project."""
        p = Path(path)
        return p if p.is_absolute() else self.root / p

    @property
    def marker(self) -> Path:
        return self.root / MARKER

    @property
    def cache(self) -> Path:
        """The caches (decoded columns, per-run results, figures)."""
        return self.marker / "cache"

    @property
    def wiki(self) -> Path:
        """The default wiki folder."""
        return self.root / "wiki"


def _marked(start: Path) -> Path | None:
    for p in (start, *start.parents):
        if (p / MARKER).is_dir():
            return p
    return None


def find_project(explicit: str | os.PathLike[str] | None = None, *, template: str | os.PathLike[str] | None = None,
                 cwd: str | os.PathLike[str] | None = None) -> Project:
    """The project (see the module docstring).

    Args:
        explicit: ``--project DIR``.
        template: the template being run; a template shipped with the tool (the demo's) says
            nothing about where the project is.
        cwd: the current folder (default: the process's).
    """
    here = Path(cwd) if cwd is not None else Path.cwd()
    if explicit is not None:
        return Project(Path(explicit).absolute())
    starts = [here]
    if template is not None and not is_shipped(Path(template)):
        starts.insert(0, Path(template).absolute().parent)
    for start in starts:
        found = _marked(start.absolute())
        if found is not None:
            return Project(found)
    return Project(here.absolute())


def project_of(folder: str | os.PathLike[str], *, cwd: str | os.PathLike[str] | None = None) -> Project:
    """The project an output folder (a check-in's) belongs to: the nearest folder holding
    ``.checkin/`` at or above it (a check-in is written inside its project), else
    :func:`find_project` from the current folder (a check-in written with ``--out`` elsewhere)."""
    found = _marked(Path(folder).absolute())
    return Project(found) if found is not None else find_project(cwd=cwd)
