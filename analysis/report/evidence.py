"""Evidence blocks in wiki pages: the marker syntax, parsing, rendering (see wiki/README.md).

A page asks for evidence with a marker pair on lines of their own::

    <!-- evidence:begin id=tracking figures=pose_error metrics=pe_p99,pe_median variants=incumbent,candidate claims=candidate_beats_incumbent experiment=my_robot -->
    (generated; rewritten by `checkin place`)
    <!-- evidence:end -->

Attributes are ``key=value`` pairs separated by spaces; list values are comma-separated.
``id`` is required and unique within the page; ``figures``, ``metrics``, ``variants``,
``claims`` and ``experiment`` are optional (``variants`` defaults to every variant of the
check-in, the incumbent first; ``experiment`` restricts the block to check-ins of that
experiment). Markers inside fenced code blocks are documentation, not blocks.

The generated body ends with a machine-readable provenance comment
(``<!-- evidence:provenance checkin=... -->``) that names the check-in it was placed from;
the wiki check reads it back.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from analysis.adjudication import runs_needed_text
from analysis.contract.folder import SAFE_NAME_RE, Checkin
from analysis.contract.headline import MARK_LEGEND, Headline, exclusion_note
from analysis.contract.records import Json, Verdict
from analysis.errors import CheckinError
from analysis.report.history_view import md_context
from analysis.report.render import fmt_number, md_environment, render

BEGIN_RE = re.compile(r"^\s*<!--\s*evidence:begin\b(?P<attrs>.*?)-->\s*$")
END_RE = re.compile(r"^\s*<!--\s*evidence:end\s*-->\s*$")
PROVENANCE_RE = re.compile(r"<!--\s*evidence:provenance\b(?P<attrs>.*?)-->")
#: a fence line: three or more backticks or tildes, then the info string (CommonMark)
FENCE_RE = re.compile(r"^\s*(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
ATTR_RE = re.compile(r"(?P<key>[A-Za-z_]+)=(?P<value>\S*)")
KEYS = ("id", "figures", "metrics", "variants", "claims", "experiment")
LIST_KEYS = ("figures", "metrics", "variants", "claims")


class EvidenceError(CheckinError):
    """A wiki page whose evidence markers are malformed or ask for something unsafe."""


@dataclass(frozen=True)
class Block:
    """One evidence block of a page; lines are 1-based, ``begin``/``end`` are the markers."""

    page: Path
    begin: int
    end: int
    id: str
    figures: tuple[str, ...]
    metrics: tuple[str, ...]
    variants: tuple[str, ...]
    claims: tuple[str, ...]
    experiment: str | None
    body: str

    @property
    def where(self) -> str:
        return f"{self.page}:{self.begin}"

    @property
    def provenance(self) -> dict[str, str] | None:
        m = PROVENANCE_RE.search(self.body)
        return parse_attrs(m.group("attrs")) if m else None


def parse_attrs(text: str) -> dict[str, str]:
    return {m.group("key"): m.group("value") for m in ATTR_RE.finditer(text)}


def check_name(name: str, where: str, what: str) -> str:
    """A name that becomes part of a file name: no ``/``, no ``..``, a plain word.

    Raises:
        EvidenceError: the name could leave the folder or is not a plain file name.
    """
    if "/" in name or "\\" in name or ".." in name or not SAFE_NAME_RE.match(name):
        raise EvidenceError(f"{where}: {what} '{name}' is not a plain name (no '/', no '..'); refusing it")
    return name


@dataclass(frozen=True)
class Fence:
    """A fenced code block of a page: its opening line and closing line (None: never closed,
    so the rest of the page is code), 1-based."""

    begin: int
    end: int | None


def fences(text: str) -> list[Fence]:
    """The fenced code blocks of ``text`` as CommonMark reads them: a fence opens with three or
    more backticks or tildes and closes with a line of at least as many of the same character
    and nothing else; a page that ends inside one is code to its end."""
    out: list[Fence] = []
    opened: tuple[int, str, int] | None = None
    for n, line in enumerate(text.splitlines(), start=1):
        m = FENCE_RE.match(line)
        if m is None:
            continue
        fence, info = m.group("fence"), m.group("info")
        if opened is None:
            if not (fence[0] == "`" and "`" in info):  # (a backtick in the info string: not a fence)
                opened = (n, fence[0], len(fence))
        elif fence[0] == opened[1] and len(fence) >= opened[2] and not info.strip():
            out.append(Fence(opened[0], n))
            opened = None
    if opened is not None:
        out.append(Fence(opened[0], None))
    return out


def _fenced(text: str) -> set[int]:
    """Every line inside a fence, the fence lines included."""
    lines: set[int] = set()
    total = text.count("\n") + 1
    for f in fences(text):
        lines.update(range(f.begin, (f.end if f.end is not None else total) + 1))
    return lines


def fence_problems(text: str) -> list[tuple[int, str, str]]:
    """(line, kind, message) for the fences of a page that hide evidence: a fence never closed
    (``unclosed-fence``: the rest of the page shows as code, so the evidence blocks below it are
    neither read nor updated) and placed evidence inside a fence (``fenced-evidence``: a block
    with its provenance line shown as code; markers without one are documentation)."""
    out: list[tuple[int, str, str]] = []
    lines = text.splitlines()
    for f in fences(text):
        end = f.end if f.end is not None else len(lines) + 1
        if f.end is None:
            out.append((f.begin, "unclosed-fence", "a code fence opened here is never closed: the rest of the page "
                        "shows as code, and evidence blocks below it are not read (`checkin place` cannot update "
                        "them); close it"))
        inside = lines[f.begin:end - 1]
        for i, line in enumerate(inside, start=f.begin + 1):
            if BEGIN_RE.match(line):
                rest = inside[i - f.begin:]
                stop = next((j for j, x in enumerate(rest) if END_RE.match(x)), len(rest))
                if any(PROVENANCE_RE.search(x) for x in rest[:stop]):
                    out.append((i, "fenced-evidence", f"an evidence block with placed evidence is inside the code "
                                f"fence opened at line {f.begin}: it shows as code and `checkin place` no longer "
                                "updates it; close the fence above it"))
    return out


def parse_page(page: Path, text: str) -> list[Block]:
    """The evidence blocks of one page.

    Raises:
        EvidenceError: an unknown attribute, a missing or duplicate id, a begin without an
            end, an end without a begin, an unsafe figure name.
    """
    blocks: list[Block] = []
    open_at: tuple[int, dict[str, str]] | None = None
    body: list[str] = []
    fenced = _fenced(text) if "``" in text or "~~" in text else set()
    ids: set[str] = set()
    for n, line in enumerate(text.splitlines(), start=1):
        if open_at is None and n in fenced:
            continue
        if (m := BEGIN_RE.match(line)):
            if open_at is not None:
                raise EvidenceError(f"{page}:{n}: evidence:begin inside the block opened at line {open_at[0]}")
            attrs = parse_attrs(m.group("attrs"))
            unknown = [k for k in attrs if k not in KEYS]
            if unknown:
                raise EvidenceError(f"{page}:{n}: unknown evidence attribute(s) {', '.join(unknown)}; valid: {', '.join(KEYS)}")
            if not attrs.get("id"):
                raise EvidenceError(f"{page}:{n}: evidence:begin needs id=...")
            if attrs["id"] in ids:
                raise EvidenceError(f"{page}:{n}: evidence id '{attrs['id']}' is used twice on this page")
            ids.add(attrs["id"])
            open_at, body = (n, attrs), []
        elif END_RE.match(line):
            if open_at is None:
                raise EvidenceError(f"{page}:{n}: evidence:end without evidence:begin")
            begin, attrs = open_at
            lists = {k: tuple(x for x in attrs.get(k, "").split(",") if x) for k in LIST_KEYS}
            where = f"{page}:{begin}"
            for fig in lists["figures"]:
                check_name(fig, where, "figure")
            blocks.append(Block(page=page, begin=begin, end=n, id=attrs["id"], experiment=attrs.get("experiment"),
                                body="\n".join(body), **lists))
            open_at = None
        elif open_at is not None:
            body.append(line)
    if open_at is not None:
        raise EvidenceError(f"{page}:{open_at[0]}: evidence:begin without evidence:end")
    return blocks


def replace_bodies(text: str, bodies: dict[int, str]) -> str:
    """``text`` with the body of each block (keyed by its begin line) replaced."""
    lines = text.splitlines(keepends=True)
    out: list[str] = []
    skipping = False
    for n, line in enumerate(lines, start=1):
        if skipping:
            if END_RE.match(line):
                skipping = False
                out.append(line)
            continue
        out.append(line)
        if n in bodies:
            if not line.endswith("\n"):
                out[-1] = line + "\n"
            if bodies[n].strip():  # an empty body leaves the markers alone together: the block unplaced
                out.append(bodies[n].rstrip("\n") + "\n")
            skipping = True
    return "".join(out)


def without_blocks(page: Path, text: str, drop: set[int]) -> str:
    """``text`` with the blocks beginning at the lines ``drop`` removed, markers and body.

    Raises:
        EvidenceError: malformed markers (see :func:`parse_page`).
    """
    gone = {n for b in parse_page(page, text) if b.begin in drop for n in range(b.begin, b.end + 1)}
    return "".join(line for n, line in enumerate(text.splitlines(keepends=True), start=1) if n not in gone)


def cleared(page: Path, text: str) -> str:
    """``text`` with every evidence block emptied (unplaced), as a new wiki starts: evidence
    placed from another project's check-ins would name folders and assets this one lacks.

    Raises:
        EvidenceError: malformed markers (see :func:`parse_page`).
    """
    return replace_bodies(text, {b.begin: "" for b in parse_page(page, text)})


# --- content ---------------------------------------------------------------------------

def asset_name(experiment: str, figure: str) -> str:
    """The stable asset file name of a figure: ``<experiment>--<figure>.png``."""
    exp = re.sub(r"[^A-Za-z0-9_.+-]", "_", experiment).strip(".") or "experiment"
    return f"{exp}--{figure}.png"


def block_variants(checkin: Checkin, block: Block) -> list[str]:
    return list(block.variants) if block.variants else checkin.variants


def block_headlines(checkin: Checkin, block: Block) -> list[list[Headline]]:
    """Per metric of the block, each variant's headline value (:mod:`analysis.contract.headline`)."""
    variants = block_variants(checkin, block)
    return [[checkin.headline(v, m) for v in variants] for m in block.metrics]


def headline_cell(h: Headline) -> str:
    """A headline value as a block shows it: ``0.0413 ± 0.001 (5 runs)`` (± the half-width of
    its 95 % t-interval), ``0.0868 (1 run)``, ``n/a`` without a usable run; a value resting on
    k of the variant's n runs says ``(k/n runs)``, the headline's mark."""
    runs = f"{h.mark} runs" if h.mark else f"{h.n} run{'s' if h.n != 1 else ''}"
    if h.value is None:
        return f"{fmt_number(None)} ({runs})" if h.mark else fmt_number(None)
    interval = h.interval()
    if interval is None:
        return f"{fmt_number(h.value)} ({runs})"
    return f"{fmt_number(h.value)} ± {fmt_number(interval.half_width, 2)} ({runs})"


def expected_cells(checkin: Checkin, block: Block) -> list[tuple[str, list[str]]]:
    """The table the block shows: per metric, the formatted value per variant (:func:`headline_cell`),
    so the wiki check finds a stale mark as it finds a stale number."""
    return [(m, [headline_cell(h) for h in heads])
            for m, heads in zip(block.metrics, block_headlines(checkin, block), strict=True)]


def provenance(checkin: Checkin, checkin_ref: str) -> dict[str, Json]:
    """Where a block's or asset's content came from (no current time: placement is repeatable)."""
    m = checkin.manifest
    return {
        "checkin": checkin_ref, "checkin_id": checkin.checkin_id, "experiment": checkin.experiment,
        "date": m.date, "finished": m.finished, "template": m.template.to_dict(),
        "logs": [{"run": x.run, "variant": x.variant, "sha256": x.sha256} for x in m.logs],
        "git_commit": m.git_commit, "tool_version": m.tool_version,
    }


def render_body(checkin: Checkin, block: Block, *, assets_rel: str, prov: dict[str, Json],
                verdicts: dict[str, Verdict]) -> str:
    """The generated Markdown between the markers of ``block``."""
    variants = block_variants(checkin, block)
    figures = [{"name": f, "src": f"{assets_rel}/{asset_name(checkin.experiment, f)}"} for f in block.figures]
    rows = [{"metric": m, "unit": checkin.unit(m), "cells": cells} for m, cells in expected_cells(checkin, block)]
    several = [v for v in variants if len(checkin.runs_of(v)) > 1]
    excluded = exclusion_note(h for heads in block_headlines(checkin, block) for h in heads)
    history = md_context(checkin, variants, block.metrics)  # evidence_history.md.j2 (issue 14)
    claims = [verdicts[c] for c in block.claims]
    return render(md_environment(), "evidence_block.md.j2", block=block, figures=figures, rows=rows,
                  variants=variants, several=several, claims=claims, prov=prov, history=history,
                  needed={v.claim_id: runs_needed_text(v) for v in claims}, excluded=excluded, legend=MARK_LEGEND)


TABLE_ROW_RE = re.compile(r"^\|(.*)\|\s*$")


def table_cells(body: str) -> list[list[str]]:
    """The data rows of the first Markdown table in ``body`` (header and rule dropped)."""
    rows = [[c.strip() for c in re.split(r"(?<!\\)\|", m.group(1))] for line in body.splitlines()
            if (m := TABLE_ROW_RE.match(line))]
    return [r for r in rows[2:]] if len(rows) >= 2 else []
