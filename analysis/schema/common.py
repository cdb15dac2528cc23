"""Helpers shared by the template and claims schemas: one-line errors at ``file:line: key.path``.

Every check returns a :class:`SchemaError` (a :class:`~analysis.yamlio.YamlError`) whose
message names the file, the line, the key path and, where it helps, the nearest valid name.
"""
from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from analysis.yamlio import Field, Path_, YamlDoc, YamlError, check_fields, suggest

_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class TemplateError(YamlError):
    """A check-in template (or claims file) that cannot be used as written."""


def name_check(value: Any) -> str | None:
    return None if _NAME.match(str(value)) else f"'{value}' must match [A-Za-z0-9_-]+ (it names a folder)"


def printable(value: Any) -> str | None:
    return None if str(value).isprintable() and str(value).strip() else f"'{one_line(str(value))}' must be a non-empty name without control characters"


def positive(value: Any) -> str | None:
    return None if value > 0 and math.isfinite(value) else f"must be a positive number, got {value}"


def non_negative(value: Any) -> str | None:
    return None if value >= 0 and math.isfinite(value) else f"must be a finite number >= 0, got {value}"


#: Longest alignment tolerance: log times are int64 nanoseconds (9.2e9 s in all).
MAX_TOLERANCE_S = 1e9


def tolerance_check(value: Any) -> str | None:
    if not (value >= 0 and math.isfinite(value)):
        return f"must be a finite number >= 0, got {value}"
    return None if value <= MAX_TOLERANCE_S else f"must be at most {MAX_TOLERANCE_S:g} s (log times are int64 nanoseconds), got {value:g}"


def coverage_check(value: Any) -> str | None:
    """A coverage threshold: a fraction in (0, 1]."""
    return None if 0 < value <= 1 else f"must be a fraction in (0, 1] (of a window's clock samples), got {value}"


def finite(value: Any) -> str | None:
    return None if math.isfinite(value) else f"must be a finite number, got {value}"


def one_line(text: str) -> str:
    """Control characters from the YAML (a name holding a newline) shown escaped: one line always."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


def fail(doc: YamlDoc, path: Path_, message: str) -> TemplateError:
    """A :class:`TemplateError` in the ``file:line: key.path: message`` form, on one line."""
    return TemplateError(one_line(str(doc.error(path, message))))


def check_mapping(doc: YamlDoc, path: Path_, data: Any, spec: Mapping[str, Field], what: str = "") -> dict[str, Any]:
    """:func:`~analysis.yamlio.check_fields` with its error as a one-line :class:`TemplateError`."""
    try:
        return check_fields(doc, path, data, spec, what=what)
    except TemplateError:
        raise
    except YamlError as err:
        raise TemplateError(one_line(str(err))) from None


def ref(doc: YamlDoc, path: Path_, name: Any, known: Mapping[str, Any] | tuple[str, ...], what: str) -> str:
    """``name`` if it is one of ``known``, else an error suggesting the nearest."""
    if not isinstance(name, str):
        raise fail(doc, path, f"expected the name of a {what} (a string), got {name!r}")
    if name not in known:
        valid = ", ".join(known) or "none defined"
        plural = what[:-1] + "ies" if what.endswith("y") and what[-2:-1] not in "aeiou" else what + "s"
        raise fail(doc, path, f"unknown {what} '{name}'{suggest(name, known)}; {plural}: {valid}")
    return name


def mapping_of(doc: YamlDoc, path: Path_, data: Any, what: str) -> dict[str, Any]:
    """A mapping of names to entries (``signals``, ``metrics``, ...); names must be identifiers."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise fail(doc, path, f"expected a mapping of {what} names to {what}s, got {type(data).__name__}")
    for name in data:
        if not isinstance(name, str) or not _IDENT.match(name):
            raise fail(doc, path + (name,), f"{what} name '{name}' must be an identifier ([A-Za-z_][A-Za-z0-9_]*)")
    return data


def regime_value(value: Any) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)

