"""Reference lines: the floors, levels and gates' bounds drawn beside the variants, one
definition for every figure of the PDF (matplotlib) and every plot of the HTML page (uPlot,
through the page data).

A reference line is never to be taken for a variant, not even where a variant runs along it
(a targeting-off variant hovering on the 0.025 floor for the whole window):

- its colour is no variant's: dark grey for floors and levels (the palette has no grey), dark
  red for gates (told from the vermilion variant by its pattern and weight);
- its pattern is no variant's: variants are solid or dashed, a reference line dotted or
  dash-dotted (round dots), and the floors of one figure each their own pattern;
- it is thinner than every variant's line, and drawn beneath the variants' lines and above
  their bands, so a variant lying on it keeps its colour and dashes from end to end and the
  line shows beside it.

Dash patterns are lengths in points (on, off, ...), as drawn at print size; the page draws the
same numbers in CSS pixels, as it does the variants' widths.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: A dot: a dash this short, drawn with round caps, is a round dot as wide as the line.
DOT = 0.01
#: Drawing order: above the variants' bands (z 1-2), beneath their lines (z 3-4).
ZORDER = 2.5
#: The dark grey of floors (a template's horizontal lines) and the grey of an ECDF's levels.
FLOOR_COLOUR = "#303030"
LEVEL_COLOUR = "#8c8c8c"
#: The dark red of a gate's bound.
GATE_COLOUR = "#a8001e"


@dataclass(frozen=True)
class RefStyle:
    """How one reference line is drawn: colour, dash pattern (points, on/off alternating,
    starting with a dash; a :data:`DOT` dash is a round dot), line width (points)."""

    colour: str
    dash: tuple[float, ...]   # () solid
    width: float

    def matplotlib(self) -> dict[str, Any]:
        """Keyword arguments of ``Axes.axhline`` / ``plot`` / ``Line2D`` (matplotlib scales a
        dash pattern by the line width: the pattern is given in widths)."""
        ls: Any = (0, tuple(d / self.width for d in self.dash)) if self.dash else "-"
        return {"color": self.colour, "lw": self.width, "ls": ls, "dash_capstyle": "round", "zorder": ZORDER}

    def to_dict(self) -> dict[str, Any]:
        """For the page's script: ``colour``, ``dash`` (canvas ``setLineDash`` lengths) and
        ``width``; every reference line there is stroked with round caps."""
        return {"colour": self.colour, "dash": list(self.dash), "width": self.width}


#: A template's floors, in their order in the figure (cycled past four).
FLOORS = (
    RefStyle(FLOOR_COLOUR, (DOT, 2.4), 1.15),                        # dots
    RefStyle(FLOOR_COLOUR, (6.0, 2.4, DOT, 2.4), 1.0),               # dash, dot
    RefStyle(FLOOR_COLOUR, (6.0, 2.2, DOT, 2.2, DOT, 2.2), 1.0),     # dash, dot, dot
    RefStyle(FLOOR_COLOUR, (DOT, 1.6, DOT, 4.5), 1.1),               # pairs of dots
)
#: Gates' bounds (cycled): dash-dot in dark red, unlike the variants' plain dashes.
GATES = (
    RefStyle(GATE_COLOUR, (7.0, 2.2, DOT, 2.2), 1.1),
    RefStyle(GATE_COLOUR, (7.0, 2.0, DOT, 2.0, DOT, 2.0), 1.1),
    RefStyle(GATE_COLOUR, (DOT, 2.4), 1.1),
)
#: An ECDF's percentile level (where a p99 sits): light grey dots.
LEVEL = RefStyle(LEVEL_COLOUR, (DOT, 2.2), 0.9)


def floor(index: int) -> RefStyle:
    """The style of a figure's ``index``-th floor."""
    return FLOORS[index % len(FLOORS)]


def gate(index: int) -> RefStyle:
    """The style of a figure's ``index``-th gate bound."""
    return GATES[index % len(GATES)]


__all__ = ["DOT", "FLOORS", "GATES", "LEVEL", "ZORDER", "RefStyle", "floor", "gate"]
