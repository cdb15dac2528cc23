r"""HTML for the publish stage: text that always shows literally, JSON that cannot end a script,
the inlined assets and the Content-Security-Policy that lets only them run.

Every string from a log or a template reaches the page through :func:`visible` (jinja2's
``finalize``, then HTML autoescaping) or inside the page's JSON (:func:`script_json`, read by
the page's script and put into the DOM as text, never as markup). A character that does not
show as itself (a control character, which HTML forbids in text; a format character such as a
bidirectional override, which would reorder what is around it) shows as its escape the way
Python writes it: U+0001 as ``\x01``, a tab as ``\t``, U+0085 as ``\u0085``, U+202E as
``\u202e``; a byte of a file name that is not UTF-8 as ``\xNN``, as
:func:`analysis.fsutil.fs_text` writes it; and a backslash as ``\\``, so a name holding the
four characters ``\x01`` never reads as one holding U+0001. Plain ASCII, so every font shows
it (the Unicode control pictures, ``␁``, are boxes in most fonts), never interpreted, and the
page stays valid HTML.

The page carries a ``Content-Security-Policy`` naming the sha256 of each inline script and
style: nothing else runs (no inline event handler, no injected ``<script>``, no network).
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
import unicodedata
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jinja2
from jinja2.sandbox import SandboxedEnvironment
from markupsafe import Markup

from analysis.errors import CheckinError
from analysis.fsutil import fs_text
from analysis.resources import REPORT_TEMPLATES

#: The jinja2 templates and the vendored JavaScript (``templates/vendor/``).
TEMPLATES_DIR = Path(os.environ.get("BREVE_TEMPLATES", REPORT_TEMPLATES))
#: The assets a page inlines, relative to :data:`TEMPLATES_DIR`.
UPLOT_JS = "vendor/uplot/uPlot.iife.min.js"
UPLOT_CSS = "vendor/uplot/uPlot.min.css"
PAGE_JS = "page.js"
PAGE_CSS = "page.css"

#: Whitespace that prose may keep (HTML shows it as a space).
_PROSE_WS = {"\t", "\n", "\r"}
#: Characters with a short escape (Python's).
_SHORT = {"\\": "\\\\", "\t": "\\t", "\n": "\\n", "\r": "\\r"}
#: Unicode categories that do not show as themselves: controls, format characters (bidi
#: overrides, zero-width joiners), lone surrogates, private use, unassigned, line and paragraph
#: separators.
_HIDDEN = {"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"}


class PublishError(CheckinError):
    """A page cannot be rendered (a missing template or asset) or written."""


def _char(ch: str, prose: bool) -> str:
    if prose and ch in _PROSE_WS:
        return ch
    if ch in _SHORT:
        return _SHORT[ch]
    code = ord(ch)
    if code < 0x20 or code == 0x7F:
        return f"\\x{code:02x}"
    if 0xD800 <= code <= 0xDFFF:
        return fs_text(ch)                 # a byte of a file name that is not UTF-8: \xNN
    if unicodedata.category(ch) in _HIDDEN or (code & 0xFFFE) == 0xFFFE or 0xFDD0 <= code <= 0xFDEF:
        return f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"
    return ch


def visible(text: object, *, prose: bool = False) -> str:
    """``text`` as a string every character of which shows as itself, each other one as its
    escape (see the module docstring); ``prose`` keeps tabs and line breaks (descriptions,
    reasons)."""
    s = str(text)
    if s.isprintable() and "\\" not in s:
        return s
    return "".join(_char(ch, prose) for ch in s)


def _finalize(value: Any) -> Any:
    if isinstance(value, Markup) or not isinstance(value, str):
        return value
    return visible(value)


def _prose(value: Any) -> Markup:
    """Prose (a description, a reason): its tabs and line breaks kept as HTML whitespace."""
    return Markup.escape(visible(value, prose=True))


def environment() -> SandboxedEnvironment:
    """The sandboxed, autoescaping environment of the page templates (undefined names fail).
    Every printed string is :func:`visible` (every character that does not show as itself as its escape, ``\\x01``);
    ``|prose`` keeps a description's tabs and line breaks."""
    env = SandboxedEnvironment(loader=jinja2.FileSystemLoader(str(TEMPLATES_DIR)), autoescape=True,
                               undefined=jinja2.StrictUndefined, finalize=_finalize, trim_blocks=True,
                               lstrip_blocks=True, keep_trailing_newline=True)
    env.filters["prose"] = _prose
    return env


def clean(data: Any) -> Any:
    """``data`` (plain JSON data) with every string made :func:`visible` (keys too)."""
    if isinstance(data, str):
        return visible(data)
    if isinstance(data, Mapping):
        return {visible(k): clean(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [clean(v) for v in data]
    return data


#: JSON characters that could end a ``<script>`` element or an HTML comment inside it, or that
#: JavaScript parsers once read as line ends; escaped as JSON ``\\uXXXX`` (the same string).
_SCRIPT_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028", "\u2029": "\\u2029"}


def script_json(data: Any) -> Markup:
    """``data`` as JSON to put inside ``<script type="application/json">``: no ``</script>``,
    no ``<!--`` can appear in it, whatever its strings hold."""
    text = json.dumps(clean(data), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    return Markup("".join(_SCRIPT_ESCAPES.get(ch, ch) for ch in text))


def asset(name: str) -> str:
    """An inlined asset's text (``templates/<name>``)."""
    path = TEMPLATES_DIR / name
    try:
        return path.read_text(encoding="utf-8")
    except OSError as err:
        raise PublishError(f"{path}: cannot read the page's {name}: {err.strerror or err} (a broken install?)") from err


def csp_hash(text: str) -> str:
    """The CSP source of an inline element's text: ``'sha256-...'``."""
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode() + "'"


def csp(scripts: list[str], styles: list[str]) -> str:
    """The page's policy: only these inline scripts and styles, images only as ``data:`` URLs, no
    network, no plugins, no forms, no base URL."""
    def sources(texts: list[str]) -> str:
        return " ".join(map(csp_hash, texts)) or "'none'"

    return (f"default-src 'none'; script-src {sources(scripts)}; style-src {sources(styles)}; img-src data:; "
            "base-uri 'none'; form-action 'none'")


def render(template: str, **context: Any) -> str:
    """Render a page template (``templates/<template>``)."""
    try:
        return environment().get_template(template).render(**context)
    except jinja2.TemplateNotFound as err:
        raise PublishError(f"{TEMPLATES_DIR / template}: page template not found ({err})") from err
    except jinja2.TemplateError as err:
        raise PublishError(f"{TEMPLATES_DIR / template}: {err}") from err


def png_data_url(path: Path) -> str | None:
    """A PNG file as a ``data:`` URL (the page stays one file); None when it cannot be read."""
    try:
        return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()
    except OSError:
        return None
