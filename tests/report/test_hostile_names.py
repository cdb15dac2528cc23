"""Any name is safe: variant names from a log's metadata (TeX and mathtext specials, Markdown
specials, non-ASCII, line breaks, thousands of characters) through ``checkin run``,
``adjudicate``, ``report`` and ``place``: every stage ends, the PDF compiles, and the names
read literally in the PDF (pdftotext), the figures, CLAIMS.md and the wiki.

The logs are real demo logs (one simulated flight, written again under each hostile variant
name), so the whole pipeline runs as it does at night.
"""
from __future__ import annotations

import random
import re
import shutil
import subprocess
import unicodedata
from pathlib import Path

import pytest

from analysis import cli
from tests.hostile_world import claims_naming, hostile_logs, hostile_template

HAVE_TEX = shutil.which("latexmk") is not None and shutil.which("pdftotext") is not None
pytestmark = [pytest.mark.tex, pytest.mark.skipif(not HAVE_TEX, reason="latexmk/pdftotext not installed")]

#: name -> what a reader sees of it in the PDF (whitespace aside; NFKC: µ is read back as μ)
HOSTILE = {
    r"\input{/etc/passwd} $x_1$ & 50% #1 {a} ~b ^c \\d": None,
    r"$\frac{1}{$ broken $^{ mathtext": None,
    "**bold** _it_ `code` [link](http://x) <b>html</b> | pipe | ~~s~~ &amp; # h !": None,
    "\u0394v \u015d \u00b5-test \u03b1\u03b2\u03b3\u2192\u2265 \u00e9\u00df \u6f22\u5b57 \U0001F600":
        "\u0394v\u015d\u03bc-test\u03b1\u03b2\u03b3\u2192\u2265\u00e9\u00df[U+6F22][U+5B57][U+1F600]",
    "line one\nline two\ttabbed": None,
    # past FULL_NAME_LIMIT (300) the list of shortened names gives its start and its length (issue 25)
    "L" + "ong-name-" * 400 + "end": "L" + ("ong-name-" * 400)[:299] + "\u2026[3,604charactersinall;thecheck-in'sJSONfilesholditwhole]",
}


TITLE = "50% of $the$ {night} & #1: \\Delta_v \u0394v \u2264 \u03b5 **not bold** <i>"
FIGURE_TITLE = "s_min(J_oplus) $\\mathrm{x}$ ^{broken \u2192 \u00b0"


def _seen(name: str, shown: str | None) -> str:
    return "".join((shown if shown is not None else name).split())


def _pdf_text(pdf: Path) -> str:
    text = subprocess.run(["pdftotext", "-raw", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    # each page's last line is its number: drop it, so a name running across a page break reads whole
    pages = [p.rstrip("\n").rsplit("\n", 1)[0] if p.rstrip("\n").rsplit("\n", 1)[-1].strip().isdigit() else p
             for p in text.split("\f")]
    return unicodedata.normalize("NFKC", "".join("".join(pages).split()))


def _md_unescape(text: str) -> str:
    """What CommonMark shows of backslash-escaped text (an escaped ASCII punctuation mark is itself)."""
    return re.sub(r"\\([!-/:-@\[-`{-~])", r"\1", text)


def _code_spans(line: str) -> list[str]:
    """The contents of the inline code spans of a Markdown line (CommonMark: a run of n
    backticks to the next run of exactly n; one space stripped from both ends when both)."""
    out, i = [], 0
    while (m := re.compile(r"`+").search(line, i)):
        fence = m.group(0)
        end = re.compile(rf"(?<!`){fence}(?!`)").search(line, m.end())
        if end is None:
            break
        body = line[m.end():end.start()]
        if len(body) > 1 and body[0] == " " and body[-1] == " ":
            body = body[1:-1]
        out.append(body)
        i = end.end()
    return out


def _world(tmp: Path, names: list[str]) -> tuple[Path, Path]:
    """Demo logs (the incumbent and one low-onset flight under every hostile name), a template
    whose claims name them (tests/hostile_world.py; the template's own words as hostile: a
    title, a figure's title), and a wiki page with an evidence block of the whole check-in."""
    logs = hostile_logs(tmp / "mcap", names, rate=10.0, duration=30.0)
    claims = claims_naming(names, '{metric: s_min_J_frac_below, op: "<=", value: 0.05}')
    template = hostile_template(tmp, logs, claims, title=TITLE, figure_title=FIGURE_TITLE)
    wiki = tmp / "wiki"
    (wiki / "assets").mkdir(parents=True)
    claims_ids = ",".join(f"hostile_{i}" for i in range(len(names)))
    (wiki / "page.md").write_text(f"# Page\n\n<!-- evidence:begin id=h figures=s_min_J metrics=pe_p99 claims={claims_ids} -->\n"
                                  "<!-- evidence:end -->\n")
    return template, wiki


def _pipeline(tmp: Path, names: dict[str, str | None]) -> None:
    template, wiki = _world(tmp, list(names))
    folder = tmp / "out" / "logs_Dec14_26" / "demo_inspection" / "run" / "checkin_PM0130"
    assert cli.main(["run", str(template), "--out", str(folder), "--no-cache", "--jobs", "1"]) == 0
    assert cli.main(["adjudicate", str(folder)]) in (0, 1)
    assert cli.main(["report", str(folder)]) == 0
    assert cli.main(["place", str(folder), "--wiki", str(wiki)]) == 0
    (report,) = (folder.parent / "reports").glob("run_*/report.pdf")
    text = _pdf_text(report)
    assert "root:" not in text  # /etc/passwd was never read
    assert unicodedata.normalize("NFKC", "".join(TITLE.split())) in text  # the template's words, literally
    assert unicodedata.normalize("NFKC", "".join(FIGURE_TITLE.split())) in _pdf_text(folder / "figures" / "s_min_J.pdf")
    md = (folder.parent.parent.parent / "CLAIMS.md").read_text()
    page = (wiki / "page.md").read_text()
    header = next(line for line in page.splitlines() if line.startswith("| metric |"))
    cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", header.strip().strip("|"))]
    for i, (name, shown) in enumerate(names.items()):
        flat = " ".join(name.split())
        # the PDF: the whole name, literally (a long one in the list of shortened names)
        assert unicodedata.normalize("NFKC", _seen(name, shown)) in text, (i, name[:60])
        # CLAIMS.md: the candidate as inline code showing the name exactly (line breaks as spaces)
        entry = md.split(f"`hostile_{i}`")[1].split("\n## ")[0]
        claim_line = next(line for line in entry.splitlines() if line.startswith("- claim: candidate"))
        assert _code_spans(claim_line)[0] == flat, (i, claim_line[:120])
        # the wiki block's table names the variant in a code cell (pipes escaped, as GitHub reads them)
        assert any(_code_spans(c) == [flat] for c in cells), (i, name[:60])
    # the figures: legends print each name literally (shortened past 28 characters), no mathtext;
    # the figure font (DejaVu Sans) has the emoji, not the CJK ideographs
    legend = _pdf_text(folder / "figures" / "s_min_J.pdf")
    for name, shown in names.items():
        if len(name) <= 28:
            drawn = _seen(name, shown).replace("[U+1F600]", "\U0001F600")
            assert unicodedata.normalize("NFKC", drawn) in legend, name
        else:  # its first 21 and last 6 characters around an ellipsis (NFKC reads it as three dots)
            head, tail = "".join(name[:21].split()), "".join(name[-6:].split())
            assert f"{head}...{tail}" in legend, name[:40]


def test_hostile_names_through_run_adjudicate_report_and_place(tmp_path: Path) -> None:
    _pipeline(tmp_path, HOSTILE)


#: characters a random name is made of: TeX, mathtext and Markdown specials, letters, Greek,
#: symbols, and what no font here has
_ALPHABET = (list("\\{}$&%#_^~<>|\"'`*[]()!-+.:;=?@ ") + list("abcXYZ019") + list("\u00e9\u00fc\u00df\u00f8\u0394\u03b1\u03c9")
             + list("\u2192\u2264\u00b1\u00b0"))


@pytest.mark.heavy
def test_random_hostile_names_through_the_pipeline(tmp_path: Path) -> None:
    rng = random.Random(20261216)
    for round_ in range(3):
        names: dict[str, str | None] = {
            "".join(rng.choice(_ALPHABET) for _ in range(rng.randint(1, 40))).strip() or "x": None for _ in range(5)}
        _pipeline(tmp_path / f"r{round_}", names)
