"""Any string from a log or a template as text matplotlib prints literally, and short names.

matplotlib reads a string with an even number of unescaped ``$`` as mathtext (and a malformed
one raises while drawing); :func:`plain` escapes every ``$`` (``\\$`` prints one literal
``$``), turns control characters and line breaks into spaces, and replaces a character the
figure font has no glyph for by ``[U+XXXX]`` (as the LaTeX report does), so a name never
changes meaning, never raises and never draws an empty box.

:func:`short_name` shortens a long name where space is short (legends, table cells), keeping
its start and end; the report and the terminal list each shortened name once in full, up to a
bound (:func:`bounded`).
"""
from __future__ import annotations

import functools
import os
import unicodedata
from collections.abc import Callable, Iterable

#: Names longer than this are shortened in legends and table cells.
NAME_LIMIT = 32
#: The ellipsis marking a shortened name.
ELLIPSIS = "\u2026"
#: A shortened name is listed in full (below the terminal's table, at the report's end) up to
#: this many characters; runs.json and the manifest hold it whole.
FULL_NAME_LIMIT = 300


def flat_name(name: str) -> str:
    """``name`` on one line: line breaks and other control characters become spaces."""
    return "".join(" " if unicodedata.category(c).startswith(("C", "Zl", "Zp")) else c for c in name)


def bounded(text: str, limit: int) -> str:
    """``text`` when it has at most ``limit`` characters, else its first ``limit`` and how many
    characters it has in all (the check-in's JSON files keep every name whole)."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}{ELLIPSIS} [{len(text):,} characters in all; the check-in's JSON files hold it whole]"


def short_name(name: str, limit: int = NAME_LIMIT) -> str:
    """``name`` when it has at most ``limit`` characters, else its start and end around an
    ellipsis (``limit`` characters in all); line breaks and other control characters become
    spaces first.

    >>> short_name("a" * 40, 12)
    'aaaaaaaa…aaa'
    """
    flat = flat_name(name)
    if len(flat) <= limit:
        return flat
    tail = max(1, (limit - 1) // 4)
    return flat[: limit - 1 - tail] + ELLIPSIS + flat[-tail:]


def short_names(names: Iterable[str], limit: int = NAME_LIMIT) -> dict[str, str]:
    """Each of ``names`` as :func:`short_name` shortens it, made distinct: two names that
    shorten alike (``floor_0p010_damping_1em3_gain_0p5_targeting_on`` and ``..._gain_0p7_...``
    both ``floor_0p010_damping_1em3…ting_on``) keep the stretch where they first differ between
    their start and end (``floor_0p…ing_1em3_gain_0p5_t…ting_on``); any still alike are
    numbered (``#2``) in sorted order. A name that fits stays as it is."""
    unique = sorted(dict.fromkeys(names))
    forms = {n: short_name(n, limit) for n in unique}
    head, tail = max(1, (limit - 2) // 3), max(1, (limit - 2) // 5)
    mid = max(1, limit - 2 - head - tail)
    for group in _alike(forms):
        flats = [flat_name(n) for n in group]
        first = len(os.path.commonprefix(flats))  # where the group's names first differ
        for n, f in zip(group, flats, strict=True):
            if len(f) <= limit:
                continue
            start = max(head, first - 3)
            if start + mid >= len(f) - tail:
                forms[n] = f[:head] + ELLIPSIS + f[len(f) - mid - tail:]
            elif start == head:
                forms[n] = f[:head + mid] + ELLIPSIS + f[-tail:]
            else:
                forms[n] = f[:head] + ELLIPSIS + f[start:start + mid] + ELLIPSIS + f[-tail:]
    for group in _alike(forms):
        for i, n in enumerate(group[1:], start=2):
            forms[n] = f"{forms[n][:max(1, limit - 1 - len(str(i)))]}#{i}"
    return forms


class Shortener:
    """How one output prints a check-in's names: each kind of them (variants, run ids, claim
    ids) shortened apart from each other (:func:`short_names`), any other name by
    :func:`short_name`; a name whose short form is not how the output would print it whole
    (``whole``: :func:`flat_name` for the terminal, as it is for the report) is remembered in
    :attr:`long` (full name -> short form, first seen first) to be listed once in full."""

    def __init__(self, *kinds: Iterable[str], whole: Callable[[str], str] = str) -> None:
        self.long: dict[str, str] = {}
        self.forms = {n: f for kind in kinds for n, f in short_names(kind).items()}
        self._whole = whole

    def __call__(self, name: str) -> str:
        short = self.forms.get(name) or short_name(name)
        if short != self._whole(name):
            self.long.setdefault(name, short)
        return short


def _alike(forms: dict[str, str]) -> list[list[str]]:
    """The groups of names (sorted) whose forms coincide."""
    by_form: dict[str, list[str]] = {}
    for n, form in forms.items():
        by_form.setdefault(form, []).append(n)
    return [sorted(g) for g in by_form.values() if len(g) > 1]


@functools.lru_cache(maxsize=1)
def _glyphs() -> frozenset[int]:
    """Code points the default figure font (DejaVu Sans, shipped with matplotlib) draws."""
    from matplotlib import font_manager, ft2font

    font = ft2font.FT2Font(font_manager.findfont("DejaVu Sans"))
    return frozenset(c for c, glyph in font.get_charmap().items() if glyph)


def plain(text: object, limit: int | None = None) -> str:
    """``text`` as a matplotlib string that prints literally (see the module docstring),
    shortened to ``limit`` characters first when given."""
    s = str(text)
    if limit is not None:
        s = short_name(s, limit)
    glyphs = _glyphs()
    out = []
    for ch in s:
        if ch == "$":
            out.append("\\$")
        elif unicodedata.category(ch).startswith(("C", "Zl", "Zp")):
            out.append(" ")
        elif ord(ch) < 128 or ord(ch) in glyphs:
            out.append(ch)
        else:
            out.append(f"[U+{ord(ch):04X}]")
    return "".join(out)


def printed(text: object, limit: int | None = None) -> str:
    """What :func:`plain` text reads as once drawn (``\\$`` is one ``$``): for tests and for
    comparing a figure's text with the name it came from."""
    return plain(text, limit).replace("\\$", "$")
