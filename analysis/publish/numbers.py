"""Numbers as the page and the CI summary print them: plain text, the report's rules.

A value has 4 significant digits; a change against the incumbent is a signed percentage while
the ratio is within 0.1..10 (or the value is 0), else the ratio (``x3.3e-04``), an absolute
difference when the incumbent is 0, ``n/a`` when either is missing: the rule of the PDF's
headline table (``analysis.report.render.tex_change`` and ``tex_change_interval``), in plain
text. An interval's half-width prints in the unit its number prints in: percentage points of
the incumbent's value, the metric's unit when that is 0.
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


def change_interval(value: float | None, ref: float | None, half_width: float | None) -> str:
    """:func:`change` with the half-width of its interval (``-73.5 ± 1.9 %``; ``+0.46 ± 0.0044``
    when ``ref`` is 0); a ratio, or a change without an interval, prints as :func:`change`."""
    v, r, h = _finite(value), _finite(ref), _finite(half_width)
    if v is None or r is None or h is None:
        return change(value, ref)
    if r == 0:
        return f"{v:+.2g} ± {h:.2g}"
    ratio = v / r
    if 0.1 <= ratio <= 10 or v == 0:
        return f"{(v - r) / abs(r) * 100:+.1f} ± {h / abs(r) * 100:.1f} %"
    return change(value, ref)


def spread(value: float | None, half_width: float | None) -> str | None:
    """A value's interval half-width in percent of the value (``± 1.5 %``; absolute for a 0);
    None without an interval (fewer than two runs)."""
    v, h = _finite(value), _finite(half_width)
    if v is None or h is None:
        return None
    return f"± {h:.2g}" if v == 0 else f"± {h / abs(v) * 100:.2g} %"
