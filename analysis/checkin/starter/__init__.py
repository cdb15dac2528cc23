"""``checkin init``: a starter check-in template written from the logs themselves, that a team
keeps.

The logs' structure gives every topic's timing (nothing decoded); the most relevant topics are
decoded once each (:mod:`.survey`, bounded); their fields become candidates with a role
(:mod:`.candidates`: measures, vectors, orientations as an angle, joints by name, phases, states;
never a time stamp); a few are made active, with a steady clock (:mod:`.choose`); each signal is
aligned by the check-in's own rule (:func:`analysis.checkin.alignment.alignment_rule`: its own
topic's rate, states held, one-shot topics constant), so the starter writes an alignment key only
where the rule alone would not fit (``hold: true``); the text is written with every name quoted
(:mod:`.render`, :mod:`.text`).

The starter is built in memory, written to a temp file beside its destination, loaded as a
template there (so it validates exactly as ``checkin run`` will read it), and only then renamed
into place: an invalid starter never replaces anything, with ``--force`` or without. ``runs.path``
is relative to the project root (the nearest folder holding ``.checkin/`` at or above the
template's folder, else the template's folder, where ``.checkin/`` is then created), which is where
``checkin run`` resolves it from anywhere inside the project.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from analysis.checkin.starter.choose import Choice, choose, experiment_name, runs_of
from analysis.checkin.starter.render import starter_text as render
from analysis.checkin.starter.survey import Survey, survey
from analysis.errors import CheckinError
from analysis.fsutil import atomic_write_checked
from analysis.project import MARKER
from analysis.schema.template import load_template

__all__ = ["Starter", "StarterError", "project_root", "starter_text", "write_starter"]


class StarterError(CheckinError):
    """No starter template can be written from these logs, or not to that file."""


@dataclass(frozen=True)
class Starter:
    """A written starter: the template, the project root its paths are relative to, what it holds."""

    path: Path
    root: Path
    logs: int
    signals: int
    left_out: int


def project_root(template: Path) -> Path:
    """The project a template at ``template`` belongs to: the nearest folder holding ``.checkin/``
    at or above its folder, else its folder."""
    folder = template.absolute().parent
    for p in (folder, *folder.parents):
        if (p / MARKER).is_dir():
            return p
    return folder


def _unique(found: Survey) -> None:
    taken: set[str] = set()
    for got in found.candidates.values():
        for c in got.candidates:
            base, n = c.name, 2
            while c.name in taken or any(d in taken for d, _ in c.derived):
                c.name, n = f"{base}_{n}", n + 1
            taken.add(c.name)
            taken.update(d for d, _ in c.derived)


def _surveyed(paths: Sequence[Path]) -> Survey:
    if not paths:
        raise StarterError("no log given")
    found = survey(paths)
    if not found.logs:
        why = found.unreadable[0] if len(found.unreadable) == 1 else \
            f"none of {len(found.unreadable)} files is a readable MCAP log: {found.unreadable[0]}; ..."
        raise StarterError(why)
    if not any(got.candidates for got in found.candidates.values()):
        why = next(iter(found.undecodable.values()), "")
        detail = f" ({why})" if why else ""
        raise StarterError(f"{paths[0]}: no channel of the log(s) decodes to a field a signal can be made of{detail}")
    _unique(found)
    return found


def _build(paths: Sequence[Path], root: Path, experiment: str | None) -> tuple[str, Survey, Choice]:
    found = _surveyed(paths)
    choice = choose(found)
    if choice.clock is None:
        raise StarterError(f"{paths[0]}: no topic can be the clock")
    named = (experiment, "given with --experiment") if experiment else experiment_name(found.logs, found, root)
    return render(found.logs, found, choice, runs_of(found.logs, found, root), named), found, choice


def starter_text(paths: Sequence[Path], *, experiment: str | None = None, root: Path | None = None) -> str:
    """The starter template for ``paths`` in the project at ``root`` (default: the current folder).

    Raises:
        StarterError: no log could be read, or none holds a field a signal can be made of.
    """
    return _build(paths, (root or Path.cwd()).absolute(), experiment)[0]


def write_starter(paths: Sequence[Path], out: Path, *, force: bool = False, experiment: str | None = None) -> Starter:
    """Write the starter template to ``out`` once it loads as a template (see the module docstring).

    Raises:
        StarterError: ``out`` exists (without ``force``) or is a folder, no template can be made,
            or the one made does not load (a bug of this module: nothing is replaced).
    """
    if out.is_dir():
        raise StarterError(f"{out}: is a folder; give the template's file name with --out")
    if out.exists() and not force:
        raise StarterError(f"{out}: already exists; pass --force to replace it, or --out another file")
    root = project_root(out)
    text, found, choice = _build(paths, root, experiment)

    def valid(staged: Path) -> None:
        try:
            load_template(staged)
        except CheckinError as err:
            raise StarterError(f"{out}: the starter does not load as a template, so nothing was written "
                               f"(please report this): {err}") from err

    written = atomic_write_checked(out, text.encode("utf-8"), valid)
    (root / MARKER).mkdir(exist_ok=True)
    return Starter(written, root, len(found.logs), len(choice.chosen), len(found.left_out))
