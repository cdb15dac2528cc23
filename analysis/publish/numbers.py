"""Numbers as the page and the CI summary print them: plain text, the report's rules.

A value has 4 significant digits; a change against the incumbent is a signed percentage while
the ratio is within 0.1..10 (or the value is 0), else the ratio (``x3.3e-04``), an absolute
difference when the incumbent is 0, ``n/a`` when either is missing: the rule of the PDF's
headline table (``analysis.report.render.tex_change``), in plain text.
"""
from __future__ import annotations

import math


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def num(value: float | int | None, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits; ``n/a`` when missing or not finite."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    v = _finite(value)
    return "n/a" if v is None else f"{v:.{digits}g}"


def change(value: float | None, ref: float | None) -> str:
    """``value`` against ``ref`` (see the module docstring)."""
    v, r = _finite(value), _finite(ref)
    if v is None or r is None:
        return "n/a"
    if r == 0:
        return "±0" if v == 0 else f"{v:+.2g}"
    ratio = v / r
    if 0.1 <= ratio <= 10 or v == 0:
        return f"{(v - r) / abs(r) * 100:+.1f} %"
    return f"x{ratio:.2g}"


def better(value: float | None, ref: float | None, direction: str | None) -> bool | None:
    """Whether ``value`` is better than ``ref`` in ``direction`` (``lower`` / ``higher``);
    None when it cannot be said (missing, equal, no direction)."""
    v, r = _finite(value), _finite(ref)
    if v is None or r is None or direction not in ("lower", "higher") or v == r:
        return None
    return (v < r) == (direction == "lower")
