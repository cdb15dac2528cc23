"""Checking the wiki's evidence against the check-ins it came from.

:func:`check_wiki` lists every :class:`Problem` (empty = OK):

- ``broken-link``: a relative link or image in a page whose target does not exist
  (an asset that was never placed or was deleted);
- ``unplaced``: an evidence block that was never filled (no provenance line);
- ``missing-checkin``: the check-in a block names cannot be read, while its experiment has
  check-ins under that output root; when it has none there (evidence placed on another
  machine: a fresh clone's committed wiki), a ``not-checked`` note says so without failing;
- ``stale-number``: a number in a block's table differs from the check-in's metrics (the one
  the block names, or ``checkin_dir`` when given), or the table's shape differs from what the
  block asks for. With ``checkin_dir``, blocks restricted to another experiment are not checked
  (that experiment's own nightly checks them);
- ``stale-verdict``: a claim in a block does not show the verdict in the check-in's
  ``verdicts.json``;
- ``stale-block``: a block placed from an older check-in than the newest one of the same
  experiment found beside it (``<logs>/logs_*/<experiment>/run/checkin_*/``), or from a
  check-in other than ``checkin_dir``;
- ``unclosed-fence``: a code fence never closed (the rest of the page shows as code, so the
  evidence blocks below it are neither read nor updated); ``fenced-evidence``: placed evidence
  (a block with its provenance line) inside a code fence, shown as code and no longer updated
  (markers in a fence without provenance are documentation);
- ``orphan-asset``: a file in ``wiki/assets/`` that no page links; ``orphan-sidecar``: a
  provenance sidecar without its asset; ``no-provenance``: an asset without a sidecar;
  ``asset-modified``: an asset whose bytes differ from the sha256 its sidecar records.
"""
from __future__ import annotations

import re
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

from analysis.contract.folder import Checkin, load_checkin, parse_manifest, read_json
from analysis.contract.layout import in_dated_layout, sibling_checkins
from analysis.errors import CheckinError
from analysis.provenance import sha256_file
from analysis.report.evidence import Block, block_variants, expected_cells, fence_problems, fences, parse_page, table_cells
from analysis.report.placer import LOCK_NAME, resolve_checkin_ref, wiki_pages

LINK_RE = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


class WikiCheckError(CheckinError):
    """The wiki folder itself cannot be checked (missing, unreadable)."""


@dataclass(frozen=True)
class Problem:
    """One finding of the check; ``blocking`` False for a note that does not fail it
    (``not-checked``: evidence placed on another machine, see :func:`check_wiki`)."""

    kind: str
    path: Path
    line: int | None
    message: str
    blocking: bool = True

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line else str(self.path)
        return f"{where}: {self.kind}: {self.message}"


def blocking(problems: list[Problem]) -> list[Problem]:
    """The problems that fail the check (notes left out)."""
    return [p for p in problems if p.blocking]


def page_links(text: str) -> list[tuple[int, str]]:
    """(line, target) of every link and image of a page outside its code fences."""
    out = []
    fenced = {n for f in fences(text) for n in range(f.begin, (f.end or text.count("\n") + 1) + 1)}
    for n, line in enumerate(text.splitlines(), start=1):
        if n in fenced:
            continue
        for m in LINK_RE.finditer(line):
            out.append((n, m.group(1)))
    return out


def is_local(target: str) -> bool:
    """A link to a file of the wiki (not a URL, not an anchor)."""
    return _is_local(target)


def _is_local(target: str) -> bool:
    return not re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) and not target.startswith(("#", "//"))


def _newest_sibling(checkin: Checkin) -> Path | None:
    """The most recently finished check-in of the same experiment under the same output root
    (a partial one never carries evidence, so it does not count)."""
    best: tuple[str, Path] | None = None
    for folder in sibling_checkins(checkin.path):
        try:
            m = parse_manifest(read_json(folder / "manifest.json", "manifest"), folder / "manifest.json")
        except CheckinError:
            continue  # an unreadable or older check-in is not a newer one
        if m.experiment != checkin.experiment or m.partial:
            continue
        if best is None or m.finished > best[0]:
            best = (m.finished, folder)
    return best[1] if best else None


def _check_block(block: Block, wiki: Path, fixed: Checkin | None, cache: dict[Path, Checkin | str]) -> list[Problem]:
    prov = block.provenance
    if prov is None or "checkin" not in prov:
        return [Problem("unplaced", block.page, block.begin, f"evidence block '{block.id}' was never placed (run `checkin place`)")]
    named = resolve_checkin_ref(prov["checkin"], wiki)
    problems: list[Problem] = []
    if fixed is not None:
        checkin = fixed
        if named.resolve() != fixed.path.resolve():
            problems.append(Problem("stale-block", block.page, block.begin,
                                    f"block '{block.id}' was placed from {named}, not from {fixed.path}"))
    else:
        key = named.resolve()
        if key not in cache:
            try:
                cache[key] = load_checkin(named, verify_figures=False)
            except CheckinError as err:
                cache[key] = str(err)
        loaded = cache[key]
        if isinstance(loaded, str):
            if in_dated_layout(named) and not any(sibling_checkins(named)):
                experiment = named.absolute().parents[1].name
                return [Problem("not-checked", block.page, block.begin,
                                f"block '{block.id}' was placed from {prov['checkin']}, and this machine has no check-in "
                                f"of {experiment} under {named.absolute().parents[3]}: its numbers cannot be checked "
                                f"here (the next check-in of {experiment} places and checks them)", blocking=False)]
            return [Problem("missing-checkin", block.page, block.begin, f"block '{block.id}': {loaded}")]
        checkin = loaded
        newest = _newest_sibling(checkin)
        if newest is not None and newest.resolve() != checkin.path.resolve():
            problems.append(Problem("stale-block", block.page, block.begin,
                                    f"block '{block.id}' was placed from {checkin.checkin_id} ({checkin.path}); "
                                    f"a newer check-in exists: {newest}"))
    verdicts = {v.claim_id: v.verdict for v in (checkin.verdicts or ())}
    for claim in block.claims:
        line = next((x for x in block.body.splitlines() if x.startswith(f"- claim `{claim}`")), None)
        want_v = verdicts.get(claim)
        if line is None or want_v is None or f"**{want_v}**" not in line:
            problems.append(Problem("stale-verdict", block.page, block.begin,
                                    f"block '{block.id}': claim {claim} does not show the check-in's verdict "
                                    f"{want_v or '(not adjudicated)'}"))
    want = expected_cells(checkin, block)
    have = table_cells(block.body)
    if len(have) != len(want):
        problems.append(Problem("stale-number", block.page, block.begin,
                                f"block '{block.id}': table has {len(have)} metric row(s), expected {len(want)}"))
        return problems
    variants = block_variants(checkin, block)
    for (metric, cells), row in zip(want, have, strict=True):
        if row[0].strip("`") != metric or len(row) != len(cells) + 2:
            problems.append(Problem("stale-number", block.page, block.begin,
                                    f"block '{block.id}': row {row[0]} does not match metric {metric} x {len(cells)} variant(s)"))
            continue
        for variant, expected, shown in zip(variants, cells, row[2:], strict=True):
            if shown != expected:
                problems.append(Problem("stale-number", block.page, block.begin,
                                        f"block '{block.id}': {metric} of {variant} reads {shown}, "
                                        f"the check-in {checkin.checkin_id} says {expected}"))
    return problems


def check_wiki(wiki_dir: Path, *, checkin_dir: Path | None = None) -> list[Problem]:
    """Every problem of the wiki's evidence (see the module docstring); empty means OK.

    Raises:
        WikiCheckError: the wiki folder does not exist.
        CheckinError: ``checkin_dir`` is given and cannot be read; a page's markers are
            malformed (EvidenceError).
    """
    wiki = Path(wiki_dir)
    if not wiki.is_dir():
        raise WikiCheckError(f"{wiki}: wiki folder not found")
    fixed = load_checkin(checkin_dir, verify_figures=False) if checkin_dir is not None else None
    assets = wiki / "assets"
    problems: list[Problem] = []
    linked: set[Path] = set()
    cache: dict[Path, Checkin | str] = {}
    for page in wiki_pages(wiki):
        text = page.read_text(encoding="utf-8")
        for line, target in page_links(text):
            if not _is_local(target):
                continue
            rel = urllib.parse.unquote(target.split("#", 1)[0])
            if not rel:
                continue
            resolved = (page.parent / rel).resolve()
            linked.add(resolved)
            if not resolved.exists():
                problems.append(Problem("broken-link", page, line, f"link target {target} does not exist"))
        problems += [Problem(kind, page, line, message) for line, kind, message in fence_problems(text)]
        for block in parse_page(page, text):
            if fixed is not None and block.experiment and block.experiment != fixed.experiment:
                continue  # another experiment's evidence: its own nightly checks it
            problems += _check_block(block, wiki, fixed, cache)
    if assets.is_dir():
        for f in sorted(assets.iterdir()):
            if f.name == LOCK_NAME or f.name.startswith(".") or f.name == "README.md" or f.is_dir():
                continue
            if f.name.endswith(".json"):
                if not f.with_name(f.name.removesuffix(".json")).exists():
                    problems.append(Problem("orphan-sidecar", f, None, "provenance sidecar without its asset"))
                continue
            if f.resolve() not in linked:
                problems.append(Problem("orphan-asset", f, None, "no wiki page links this asset"))
            sidecar = f.with_name(f.name + ".json")
            if not sidecar.exists():
                problems.append(Problem("no-provenance", f, None, f"no provenance sidecar {sidecar.name}"))
                continue
            try:
                recorded = read_json(sidecar, "provenance sidecar").get("sha256")
            except (CheckinError, AttributeError):
                problems.append(Problem("no-provenance", sidecar, None, "sidecar is not a JSON object"))
                continue
            if recorded != sha256_file(f):
                problems.append(Problem("asset-modified", f, None, "bytes differ from the sha256 its sidecar records"))
    return problems
