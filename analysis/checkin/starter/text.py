"""Names and text as they land in the starter's YAML: every value quoted when it must be, every
comment one line, every identifier a valid (and bounded) key.

A name read from a log can hold anything a file can: quotes, ``#``, a newline, a YAML word
(``on``, ``null``), 250,000 characters. :func:`scalar` writes it as a plain YAML scalar only
when it parses back as the same string, else double-quoted with every character YAML does not
print literally escaped; :func:`comment` makes any text one comment-safe line.
"""
from __future__ import annotations

import hashlib
import math
import re

#: plain scalars: a letter, underscore or slash first (never a number), then the usual name characters
_PLAIN = re.compile(r"[A-Za-z_/][A-Za-z0-9_./-]*")
#: words YAML 1.1 reads as booleans or null
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null"}
#: an identifier (signal, window and metric names) is at most this long
IDENT_MAX = 48
#: a comment shows at most this many characters of one name or value
COMMENT_MAX = 80


def _escape(ch: str) -> str:
    if ch == "\\":
        return "\\\\"
    if ch == '"':
        return '\\"'
    if ch == "\n":
        return "\\n"
    if ch == "\t":
        return "\\t"
    code = ord(ch)
    if ch.isprintable() and not (0xD800 <= code <= 0xDFFF) and code != 0xFEFF:
        return ch
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def scalar(value: object) -> str:
    """``value`` as a YAML scalar (lists as flow sequences) that reads back exactly."""
    if isinstance(value, list):
        return "[" + ", ".join(scalar(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return number(value)
    text = str(value)
    if _PLAIN.fullmatch(text) and text.lower() not in _YAML_WORDS:
        return text
    return '"' + "".join(_escape(ch) for ch in text) + '"'


def number(value: float) -> str:
    """A number YAML 1.1 reads back as one (``2e-08`` is a string there: ``2.0e-08`` is not)."""
    text = repr(value) if isinstance(value, int) or not float(value).is_integer() or abs(value) >= 1e16 else repr(float(value))
    mantissa, e, exp = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exp}"
    return text


def shown(value: object, limit: int = COMMENT_MAX) -> str:
    """Any text as one printable line (control characters escaped), shortened to ``limit``."""
    text = "".join(_escape(ch) if not ch.isprintable() else ch for ch in str(value))
    return text if len(text) <= limit else text[:limit - 3] + "..."


def comment(text: str) -> str:
    """``text`` made safe to follow a ``#`` on one line (no line break can end the comment early)."""
    return "".join(_escape(ch) if not ch.isprintable() else ch for ch in text)


def ident(*parts: str) -> str:
    """An identifier made of ``parts`` (``/arm/joint_states``, ``position``, ``elbow`` ->
    ``arm_joint_states_position_elbow``), at most :data:`IDENT_MAX` characters (a long one keeps a
    hash of the whole, so two long names stay apart)."""
    name = re.sub(r"[^A-Za-z0-9_]+", "_", "_".join(p for p in parts if p)).strip("_") or "signal"
    if not re.match(r"[A-Za-z_]", name):
        name = f"s_{name}"
    if len(name) > IDENT_MAX:
        digest = hashlib.sha256(name.encode()).hexdigest()[:6]
        name = f"{name[:IDENT_MAX - 7].rstrip('_')}_{digest}"
    return name


def flow(mapping: dict[str, object]) -> str:
    """A flow mapping ``{k: v, ...}`` with every value through :func:`scalar`."""
    return "{" + ", ".join(f"{k}: {scalar(v)}" for k, v in mapping.items()) + "}"


def seconds(value: float) -> float:
    """A duration rounded up to 3 significant digits (a tolerance is never below its rule)."""
    if value <= 0:
        return 0.0
    scale = 10.0 ** (2 - math.floor(math.log10(value)))
    return float(f"{math.ceil(value * scale - 1e-9) / scale:.3g}")
