"""The check-in as a Markdown summary (``--summary FILE``): a CI job summary or a pull-request comment.

The verdicts (each with its deciding reason), the headline table with each variant's change
against the incumbent (the page's table: :func:`analysis.publish.page.headline_table`, from the
one :class:`~analysis.contract.headline.Headline` record), the steps of the night in the
history, and a link to the check-in's page. GitHub-flavoured Markdown that GitLab renders too;
every name is escaped (HTML and Markdown), so a variant called ``<img src=x onerror=...>``
prints as text.
"""
from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

from analysis.contract.folder import Checkin
from analysis.contract.history import load_history
from analysis.contract.records import ContractError, Verdict
from analysis.fsutil import atomic_write_text
from analysis.provenance import stamp
from analysis.publish.html import visible
from analysis.publish.numbers import change, num
from analysis.publish.page import headline_table

#: The deciding reason is cut to this many characters (the page and the PDF have it whole).
REASON_CHARS = 300
#: Names longer than this are cut in the tables (start and end kept).
NAME_CHARS = 60
#: Markdown punctuation that can change how text inline prints (a name never starts a line here)
_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]|~])")
VERDICT_MARK = {"REJECT": "❌ REJECT", "INCONCLUSIVE": "⚠️ INCONCLUSIVE", "ACCEPT": "✅ ACCEPT"}


def md(text: object, limit: int | None = None) -> str:
    """``text`` as Markdown that prints literally in a table cell: HTML escaped, Markdown's
    punctuation backslash-escaped, control characters as their escapes (``\\x01``), line breaks as spaces."""
    s = visible(str(text).replace("\r", " ").replace("\n", " ").replace("\t", " "))
    if limit is not None and len(s) > limit:
        tail = max(1, limit // 4)
        s = s[: limit - tail - 1] + "…" + s[-tail:]
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(r"\\\1", s)


def _cut(text: str, limit: int = REASON_CHARS) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 1].rstrip() + "…"


def summary_markdown(checkin: Checkin, verdicts: Sequence[Verdict], *, page_link: str | None = None) -> str:
    """The summary (see the module docstring); ``page_link``: where the check-in's page is (a URL
    or a path relative to the summary), None for no link."""
    m = checkin.manifest
    out = [f"## {md(m.title or m.experiment)}", "",
           f"Check-in {md(m.checkin_id)} of **{md(m.experiment)}**, night {md(m.date)}; incumbent "
           f"**{md(m.incumbent, NAME_CHARS)}**." + (f" [The check-in's page]({page_link})" if page_link else ""), ""]
    if m.problems:
        out += [f"**Partial check-in** ({len(m.problems)} problem(s)):", ""]
        out += [f"- {md(p)}" for p in m.problems] + [""]
    out += ["### Verdicts", ""]
    if not verdicts:
        out += ["No claims adjudicated." if checkin.adjudication is None else "No claims declared.", ""]
    else:
        tally = ", ".join(f"{sum(1 for v in verdicts if v.verdict == k)} {k}" for k in VERDICT_MARK
                          if any(v.verdict == k for v in verdicts))
        out += [tally, "", "| claim | verdict | candidate vs incumbent | deciding reason |", "|---|---|---|---|"]
        for v in verdicts:
            who = f"{md(v.candidate, NAME_CHARS)} vs {md(v.incumbent, NAME_CHARS)}"
            if v.regime:
                who += ", " + md(", ".join(f"{k}={x}" for k, x in v.regime.items()))
            out.append(f"| {md(v.claim_id, NAME_CHARS)} | {VERDICT_MARK.get(v.verdict, md(v.verdict))} | {who} | "
                       f"{md(_cut(v.reasons[0]) if v.reasons else '')} |")
        out.append("")
    table = headline_table(checkin, verdicts)
    if table["columns"]:
        out += ["### Headline numbers", "",
                "Means over each variant's runs ± their 95 % interval, a damaged run or a value of low coverage left "
                "out ((k/n): a mean of k of its n runs); below each value its change against the incumbent ± its 95 % "
                "interval (better / worse in the direction the metric or a claim declares, only when that interval "
                "excludes no change).", ""]
        head = ["variant"] + [f"{md(c['metric'])}" + (f" [{md(c['unit'])}]" if c["unit"] and c["unit"] != "1" else "")
                              + {"lower": " ↓", "higher": " ↑"}.get(c["direction"] or "", "") for c in table["columns"]]
        out += ["| " + " | ".join(head) + " |", "|---" + "|---:" * len(table["columns"]) + "|"]
        for r in table["rows"]:
            cells = [md(r["variant"], NAME_CHARS) + (" (incumbent)" if r["incumbent"] else "")
                     + (f" ({r['runs']} runs)" if r["runs"] != 1 else "")]
            for c in r["cells"]:
                text = md(c["value"]) + (f" {md(c['spread'])}" if c["spread"] else "") + \
                    (f" ({c['mark']})" if c["weak"] else "")
                if c["change"] is not None:
                    word = {True: " better", False: " worse"}.get(c["better"], "")
                    text += f"<br>{md(c['change'])}{word}"
                cells.append(text)
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
        if table["excluded"]:
            out += [f"{md(table['legend'])}. Left out of these values:", "", *(f"- {md(x)}" for x in table["excluded"]), ""]
    try:
        note = load_history(checkin.path)
    except ContractError as err:
        note = None
        out += [f"History: cannot be read: {md(err)}", ""]
    if note is not None:
        out += ["### Tonight in the history", ""]
        if note.steps:
            out += [f"- **{md(s.kind)}**: {md(s.metric)} of {md(s.variant, NAME_CHARS)} {num(s.before)} → {num(s.after)} "
                    f"({md(change(s.after, s.before))}); changed: {md('; '.join(c.text() for c in s.changes) or 'nothing recorded')}"
                    for s in note.steps]
        else:
            out.append(f"No step on this night (night {note.nights} of the history).")
        out.append("")
    st = stamp(checkin.adjudication.git_commit if checkin.adjudication else checkin.commit())
    out.append(f"<sub>breve-checkin {md(st['tool_version'])} at git {md(st['git_commit'][:12])}; template sha256 "
               f"{md(m.template.sha256[:12])}; check-in finished {md(m.finished)}.</sub>")
    return "\n".join(out) + "\n"


def write_summary(path: Path, checkin: Checkin, verdicts: Sequence[Verdict], *, page_link: str | None = None) -> Path:
    """Write the summary atomically (``page_link`` default: the page relative to ``path``, when it exists)."""
    if page_link is None:
        page = checkin.path / "index.html"
        if page.is_file():
            page_link = "/".join(Path(os.path.relpath(page.absolute(), Path(path).absolute().parent)).parts)
    return atomic_write_text(path, summary_markdown(checkin, verdicts, page_link=page_link))
