"""Jinja2 environments for the report stage: LaTeX (escaped by default) and Markdown.

Both are :class:`jinja2.sandbox.SandboxedEnvironment` over the repository's ``templates/``
folder with :class:`jinja2.StrictUndefined`, so a template cannot reach Python internals
and a misspelt variable fails instead of rendering empty.

LaTeX: delimiters ``\\VAR{...}``, ``\\BLOCK{...}``, ``\\#{...}`` (they cannot clash with TeX
braces in the template text). Autoescaping is done by ``finalize``: every value printed with
``\\VAR{}`` goes through :func:`tex_escape` unless it is a :class:`TexSafe` string produced
by one of our own filters (``num``, ``pct``, ``tt``...). A string from a log or a template
therefore always prints literally.
"""
from __future__ import annotations

import math
import os
import re
import unicodedata
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jinja2
from jinja2.sandbox import SandboxedEnvironment

from analysis.errors import CheckinError
from analysis.plots.text import bounded
from analysis.resources import REPORT_TEMPLATES

#: The jinja2 templates of this stage.
TEMPLATES_DIR = Path(os.environ.get("BREVE_TEMPLATES", REPORT_TEMPLATES))


class RenderError(CheckinError):
    """A template that is missing or fails to render."""


class TexSafe(str):
    """A string that is already LaTeX (made by our filters); printed as is."""


# Characters special to TeX or turned into ligatures/odd glyphs by OT1 roman fonts. They
# are printed as upright typewriter glyphs by code (\brevechar{n}, defined in report.tex.j2), which
# copy out of the PDF as the literal ASCII character.
_TT_CHARS = {c: f"\\brevechar{{{ord(c)}}}" for c in "\\{}$&%#_^~<>|\""}
# cmtt's 39 and 96 are curly quotes; 13 and 18 are the straight quote and the grave (as upquote)
_TT_CHARS.update({"'": "\\brevechar{13}", "`": "\\brevechar{18}"})
_TT_CHARS["-"] = "-{}"  # stop -- and --- ligatures


def _greek() -> dict[str, str]:
    """Greek letters as the Computer Modern math glyphs pdflatex has (report.tex.j2 maps the
    glyph names that would copy out as another code point: Delta, mu); the capitals drawn like
    Latin ones print as those letters (the same glyph in any Greek font)."""
    names = ("alpha beta gamma delta varepsilon zeta eta theta iota kappa lambda mu nu xi o pi rho "
             "varsigma sigma tau upsilon varphi chi psi omega").split()
    out = {chr(0x3B1 + i): ("o" if n == "o" else f"\\ensuremath{{\\{n}}}") for i, n in enumerate(names)}
    out.update({"\u03d1": "\\ensuremath{\\vartheta}", "\u03d5": "\\ensuremath{\\phi}",
                "\u03f5": "\\ensuremath{\\epsilon}", "\u03d6": "\\ensuremath{\\varpi}",
                "\u03f1": "\\ensuremath{\\varrho}"})
    capitals = "A B Gamma Delta E Z H Theta I K Lambda M N Xi O Pi P - Sigma T Upsilon Phi X Psi Omega".split()
    for i, n in enumerate(capitals):
        if n != "-":
            out[chr(0x391 + i)] = n if len(n) == 1 else f"\\ensuremath{{\\{n}}}"
    return out


# Symbols printed as Computer Modern glyphs that copy out of the PDF as themselves (checked
# with pdftotext: tests/report/test_tex_fuzz.py); others print as [U+XXXX].
_TEXT_SYMBOLS = {
    **_greek(),
    "\u00b5": "\\ensuremath{\\mu}", "\u00b0": "\\ensuremath{^\\circ}", "\u00d7": "\\ensuremath{\\times}",
    "\u00b1": "\\ensuremath{\\pm}", "\u00f7": "\\ensuremath{\\div}", "\u00b7": "\\ensuremath{\\cdot}",
    "\u00ac": "\\ensuremath{\\neg}", "\u2013": "--", "\u2014": "---", "\u2212": "\\ensuremath{-}",
    "\u2018": "`", "\u2019": "'", "\u201c": "``", "\u201d": "''", "\u2026": "\\ldots{}",
    "\u0131": "\\i{}", "\u0237": "\\j{}", "\u0153": "\\oe{}", "\u0152": "\\OE{}",
    **{k: f"\\ensuremath{{\\{v}}}" for k, v in {
        "\u2192": "rightarrow", "\u2190": "leftarrow", "\u2194": "leftrightarrow", "\u21d2": "Rightarrow",
        "\u21d0": "Leftarrow", "\u21d4": "Leftrightarrow", "\u2191": "uparrow", "\u2193": "downarrow",
        "\u2264": "leq", "\u2265": "geq", "\u2248": "approx", "\u2261": "equiv", "\u223c": "sim",
        "\u221e": "infty", "\u2213": "mp", "\u2022": "bullet", "\u221a": "surd", "\u2202": "partial",
        "\u2207": "nabla", "\u2208": "in", "\u2282": "subset", "\u222a": "cup", "\u2229": "cap",
        "\u2200": "forall", "\u2203": "exists", "\u2205": "emptyset", "\u2032": "prime", "\u2020": "dagger",
        "\u2021": "ddagger", "\u27e8": "langle", "\u27e9": "rangle", "\u221d": "propto", "\u22a5": "perp",
        "\u2225": "parallel", "\u226a": "ll", "\u226b": "gg", "\u2295": "oplus", "\u2297": "otimes",
        "\u2113": "ell", "\u2227": "wedge", "\u2228": "vee", "\u2217": "ast", "\u266f": "sharp"}.items()},
}
# Latin-1 letters that pdflatex's utf8 input and OT1 fonts render (no eth/thorn in OT1).
_LATIN1_OK = {chr(c) for c in range(0xC0, 0x100)} - set("\u00d0\u00de\u00f0\u00fe\u00d7\u00f7")
# Combining accents OT1 composes (so an accented Latin letter prints, and copies out, as itself).
_ACCENTS = {"\u0300": "`", "\u0301": "'", "\u0302": "^", "\u0303": "~", "\u0308": '"', "\u0304": "=",
            "\u0306": "u", "\u0307": ".", "\u030b": "H", "\u030c": "v", "\u030a": "r", "\u0327": "c"}
#: A run of more than this many characters without a space gets a break point every
#: :data:`_BREAK_EVERY` characters, so a very long name wraps instead of overflowing (or, in a
#: table cell, stopping the compile with ``Dimension too large``).
_LONG_RUN = 20
_BREAK_EVERY = 10


def _accented(ch: str) -> str | None:
    """``\\v{c}`` for a Latin letter with accents OT1 composes; None for anything else."""
    parts = unicodedata.normalize("NFD", ch)
    base, marks = parts[0], parts[1:]
    if not marks or not ("A" <= base <= "Z" or "a" <= base <= "z") or any(m not in _ACCENTS for m in marks):
        return None
    out = "\\i{}" if base == "i" and marks[0] not in ("\u0327",) else base
    for m in marks:
        out = f"\\{_ACCENTS[m]}{{{out}}}"
    return out


def _escape_char(ch: str) -> str:
    if ch in _TT_CHARS:
        return _TT_CHARS[ch]
    if " " <= ch <= "~":
        return ch
    if ch in _TEXT_SYMBOLS:
        return _TEXT_SYMBOLS[ch]
    if ch in _LATIN1_OK:
        return ch
    if unicodedata.category(ch).startswith(("C", "Z")):
        return " "
    return _accented(ch) or f"\\brevechar{{91}}U+{ord(ch):04X}\\brevechar{{93}}"


#: Longest text one value prints in the .tex (a name, a title, a reason): a longer one is cut
#: there and says how long it is in full (the check-in's JSON files keep every value whole).
#: A 250,000-character variant name or a 900 kB title otherwise made a .tex line longer than
#: pdflatex's buffer (200,000 characters), and every report failed to compile.
TEX_TEXT_LIMIT = 2000
#: Escaped pieces per line of the .tex: a long value continues on the next line after a ``%``
#: (TeX drops the comment and the line end), so no line nears pdflatex's buffer, however many
#: values a line of the template holds.
_PIECES_PER_LINE = 400


def _lines(pieces: list[str]) -> str:
    """The pieces joined, a ``%`` line end every :data:`_PIECES_PER_LINE` (never before a space:
    TeX skips a line's leading spaces)."""
    if len(pieces) <= _PIECES_PER_LINE:
        return "".join(pieces)
    out: list[str] = []
    since = 0
    for piece in pieces:
        if since >= _PIECES_PER_LINE and piece != " ":
            out.append("%\n")
            since = 0
        out.append(piece)
        since += 1
    return "".join(out)


def tex_escape(value: Any, breaks: bool = True, long_run: int = _LONG_RUN, every: int = _BREAK_EVERY) -> str:
    """Escape any text for LaTeX body text; nothing in it is ever read as a command.

    Printable ASCII prints literally; TeX specials become typewriter glyphs by code;
    control characters and line breaks become spaces; Latin letters (accented ones
    composed), Greek and common symbols print as themselves; any other code point prints as
    ``[U+XXXX]``. A run of more than :data:`_LONG_RUN` characters without a space may break
    every :data:`_BREAK_EVERY` characters (unless ``breaks`` is false: a hash in a table);
    ``long_run`` and ``every`` change those two for a narrow column's header. Text longer
    than :data:`TEX_TEXT_LIMIT` characters is cut there (:func:`bounded`), and a long value
    spans several lines of the .tex.
    """
    pieces = [_escape_char(ch) for ch in bounded(str(value), TEX_TEXT_LIMIT)]
    if len(pieces) <= long_run or not breaks:
        return _lines(pieces)
    out: list[str] = []
    run: list[str] = []

    def flush() -> None:
        if len(run) > long_run:
            for i in range(0, len(run), every):
                out.extend(run[i:i + every])
                if i + every < len(run):
                    out.append("\\allowbreak{}")
        else:
            out.extend(run)
        run.clear()

    for piece in pieces:
        if piece == " ":
            flush()
            out.append(piece)
        else:
            run.append(piece)
    flush()
    return _lines(out)


def _finalize(value: Any) -> str:
    if isinstance(value, TexSafe):
        return str(value)
    if value is None:
        return "--"
    return tex_escape(value)


def fmt_number(value: Any, digits: int = 4) -> str:
    """A number as plain text with ``digits`` significant digits (shared with the wiki)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}g}"


#: Significant digits of the report's numbers.
DIGITS = 3
#: A column (or a lone number) prints in scientific notation when one of its non-zero values
#: is below :data:`SCI_BELOW` or at least :data:`SCI_FROM` in magnitude; else in fixed notation.
SCI_BELOW = 1e-3
SCI_FROM = 1e5


def _finite(value: Any) -> float | None:
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def number_form(values: Any) -> str:
    """``"sci"`` or ``"fixed"``: the one notation for all of ``values`` (a table column)."""
    mags = [abs(v) for v in map(_finite, values) if v]
    return "sci" if mags and (min(mags) < SCI_BELOW or max(mags) >= SCI_FROM) else "fixed"


def tex_number(value: Any, form: str | None = None, digits: int = DIGITS) -> TexSafe:
    """A number with ``digits`` significant digits in notation ``form`` (``sci``: ``$3.30
    \\times10^{-6}$``; ``fixed``: ``0.0868``; None: the number's own, as for a column of one);
    integers print whole, a missing or non-finite value as ``--``."""
    v = _finite(value)
    if v is None:
        return TexSafe("--")
    if isinstance(value, int):
        return TexSafe(f"${value}$" if value < 0 else str(value))
    form = form or number_form([v])
    if v == 0:
        return TexSafe("0")
    if form == "sci":
        mantissa, exp = f"{v:.{digits - 1}e}".split("e")
        return TexSafe(f"${mantissa}\\times10^{{{int(exp)}}}$")
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(v))))
    text = f"{v:.{decimals}f}"
    return TexSafe(f"${text}$" if text.startswith("-") else text)


def tex_column(values: Any, digits: int = DIGITS) -> list[TexSafe]:
    """Every value of a table column in the column's one notation (:func:`number_form`)."""
    values = list(values)
    form = number_form(values)
    return [tex_number(v, form, digits) for v in values]


def tex_num(value: Any, digits: int = DIGITS) -> TexSafe:
    """A lone number for LaTeX (:func:`tex_number` in its own notation)."""
    return tex_number(value, None, digits)


def tex_change(value: Any, ref: Any) -> TexSafe:
    """``value`` against ``ref``: a signed percentage while the ratio is within 0.1..10 (same
    sign) or the value is 0, else the ratio (``$\\times3.3\\times10^{-4}$``); an absolute difference when
    ``ref`` is 0; ``--`` when either is missing."""
    v, r = _finite(value), _finite(ref)
    if v is None or r is None:
        return TexSafe("--")
    if r == 0:
        if v == 0:
            return TexSafe("$\\pm0$")
        return TexSafe(f"${'+' if v > 0 else ''}{_math(tex_num(v, 2))}$")
    ratio = v / r
    if 0.1 <= ratio <= 10 or v == 0:
        return tex_pct((v - r) / abs(r))
    return TexSafe(f"$\\times{_math(tex_num(ratio, 2))}$")


def tex_change_interval(value: Any, ref: Any, half_width: Any) -> TexSafe:
    """:func:`tex_change` with the half-width of the change's interval in the unit the change
    prints in: percentage points of ``ref`` (``$+10.7$\\allowbreak${\\pm}0.4$\\%``: one
    decimal, none from 100 points or a half-width of 10 on, ``$-100{\\pm}0$\\%``), the metric's
    unit when ``ref`` is 0, the half-width to the change's last digit (``$+0.46{\\pm}0.04$``,
    ``$+1.0{\\pm}0.0$``; one significant digit beside a power of ten); a
    ratio (past tenfold) or a change without an interval (``half_width`` None) prints as
    :func:`tex_change` does. Tight (no space around the signs): eight of them side by side fit
    page 1's width in 8 pt; one that does not fit its column breaks before its ``\\pm``."""
    v, r, h = _finite(value), _finite(ref), _finite(half_width)
    if v is None or r is None or h is None:
        return tex_change(value, ref)
    if r == 0:
        text = _math(tex_num(v, 2))
        # the half-width to the change's last digit, as a percentage's is to its one decimal
        decimals = len(text.partition(".")[2]) if "\\times" not in text else None
        half_text = _math(tex_num(h, 1)) if decimals is None else f"{h:.{decimals}f}"
        return _pm(f"{'+' if v > 0 else ''}{text}", half_text, "")
    ratio = v / r
    if 0.1 <= ratio <= 10 or v == 0:
        points, half = (v - r) / abs(r) * 100, h / abs(r) * 100
        d = 1 if abs(points) < 99.95 and half < 9.95 else 0
        return _pm(f"{points:+.{d}f}", f"{half:.{d}f}", "\\%")
    return tex_change(value, ref)


def _pm(change: str, half: str, unit: str) -> TexSafe:
    """``change{\\pm}half unit`` in one line where its column has the room, else broken before
    the ``\\pm`` (each part kept whole)."""
    return TexSafe(f"\\mbox{{${change}$}}\\allowbreak\\mbox{{${{\\pm}}{half}${unit}}}")


def _math(tex: str) -> str:
    """The inside of a number printed by :func:`tex_number` (``$...$`` stripped)."""
    return tex[1:-1] if tex.startswith("$") and tex.endswith("$") else tex


def tex_pct(value: Any) -> TexSafe:
    """A signed relative change in percent (``$+12.3$\\,\\%``); missing -> ``--``."""
    v = _finite(value)
    if v is None:
        return TexSafe("--")
    return TexSafe(f"${v * 100:+.1f}$\\,\\%")


def tex_header(value: Any) -> TexSafe:
    """A name for a narrow column's header: it may break after an underscore (as anywhere),
    and inside a part longer than 10 characters every 8."""
    parts = str(value).split("_")
    return TexSafe(_TT_CHARS["_"].join(tex_escape(p, long_run=10, every=8) for p in parts))


def tex_tt(value: Any) -> TexSafe:
    """Escaped text in typewriter (identifiers: variants, metrics, claim ids, hashes)."""
    return TexSafe(f"\\texttt{{{tex_escape(value)}}}")


#: Markdown's inline specials, backslash-escaped (CommonMark: a backslash before ASCII
#: punctuation makes it literal): emphasis, code, links and images, HTML, tables,
#: strikethrough, entities.
_MD_SPECIALS = re.compile(r"([\\`*_\[\]<>|~&])")


def md_escape(value: Any) -> str:
    """Text for Markdown prose and table cells that renders literally: whitespace (line breaks
    included) collapsed to single spaces, every inline special backslash-escaped."""
    text = " ".join(str(value).split())
    return _MD_SPECIALS.sub(r"\\\1", text)


def md_code(value: Any, table: bool = False) -> str:
    """Inline code that shows ``value`` literally: a fence one backtick longer than any run of
    backticks inside (padded when the text starts or ends with one); in a table cell
    (``table``) a pipe is escaped, as GitHub's tables require even inside code."""
    text = " ".join(str(value).split())
    if table:
        text = text.replace("|", "\\|")
    if not text:
        return "` `"
    fence = "`" * (max((len(m) for m in re.findall(r"`+", text)), default=0) + 1)
    pad = " " if text[0] == "`" or text[-1] == "`" else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _environment(**kw: Any) -> SandboxedEnvironment:
    return SandboxedEnvironment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        **kw,
    )


def tex_environment() -> SandboxedEnvironment:
    """The LaTeX environment (see the module docstring)."""
    env = _environment(
        block_start_string="\\BLOCK{", block_end_string="}",
        variable_start_string="\\VAR{", variable_end_string="}",
        comment_start_string="\\#{", comment_end_string="}",
        line_comment_prefix="%#", trim_blocks=True, lstrip_blocks=True,
        autoescape=False, finalize=_finalize,
    )
    filters: dict[str, Callable[..., Any]] = {
        "num": tex_num, "pct": tex_pct, "tt": tex_tt, "tex": lambda v: TexSafe(tex_escape(v)),
        "hash": lambda v: TexSafe(f"\\texttt{{{tex_escape(v, breaks=False)}}}"),
        "brk": tex_header,
    }
    env.filters.update(filters)
    return env


def md_environment() -> SandboxedEnvironment:
    """The Markdown environment (CLAIMS.md entries, wiki evidence blocks)."""
    env = _environment(trim_blocks=True, lstrip_blocks=True, autoescape=False)
    env.filters.update({"md": md_escape, "code": md_code, "cell_code": lambda v: md_code(v, table=True),
                        "num": fmt_number})
    return env


def render(env: SandboxedEnvironment, name: str, **context: Any) -> str:
    """Render ``templates/<name>`` with ``context``.

    Raises:
        RenderError: the template is missing, has a syntax error or uses an undefined name.
    """
    try:
        return env.get_template(name).render(**context)
    except jinja2.TemplateNotFound:
        raise RenderError(f"{TEMPLATES_DIR / name}: template not found") from None
    except jinja2.TemplateSyntaxError as err:
        raise RenderError(f"{err.filename or TEMPLATES_DIR / name}:{err.lineno}: template syntax error: {err.message}") from None
    except (jinja2.UndefinedError, jinja2.exceptions.SecurityError) as err:
        raise RenderError(f"{TEMPLATES_DIR / name}: cannot render: {err}") from None
