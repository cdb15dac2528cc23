"""Placing a check-in's evidence in the wiki: figures, numbers, verdicts, provenance.

:func:`place` reads a check-in folder and the wiki's pages, and for every evidence block
(syntax: :mod:`analysis.report.evidence`, documented in wiki/README.md) that applies to
the check-in's experiment:

- copies each named figure's PNG to ``wiki/assets/<experiment>--<figure>.png`` (a stable
  name, so pages keep their links across nights) with a provenance sidecar
  ``<asset>.json`` (check-in id and path, template, date, input hashes, git commit);
- rewrites the block's body: the figures, a table of the named metrics per variant taken
  from metrics.json (never retyped), the named claims' verdicts from verdicts.json, and a
  provenance line.

Nothing outside the block markers changes, and nothing in the output depends on the clock:
a second placement of the same check-in writes no byte. Every target path is resolved and
must stay inside the wiki folder (a symlink that leaves it, or a name with ``/`` or ``..``,
is refused before anything is written). The wiki is locked (``wiki/assets/.lock``) while
placing.
"""
from __future__ import annotations

import json
import os
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path

from analysis.contract.folder import Checkin, load_checkin
from analysis.contract.records import Json, Verdict
from analysis.errors import CheckinError
from analysis.fsutil import atomic_write_many, clear_stale_temps, file_lock
from analysis.provenance import sha256_bytes
from analysis.report.evidence import (
    PROVENANCE_RE,
    Block,
    asset_name,
    check_name,
    fence_problems,
    parse_attrs,
    parse_page,
    provenance,
    render_body,
    replace_bodies,
)

LOCK_NAME = ".lock"


class PlaceError(CheckinError):
    """Evidence that cannot be placed: a missing figure or verdict, an unsafe path."""


class PartialCheckin(PlaceError):
    """The check-in has problems (a failed run, an empty window): nothing of it is placed."""


class BlockUnfilled(PlaceError):
    """One block asks for what this check-in lacks (a variant, metric, figure or verdict):
    that block is left as it was and reported; the others are placed."""


@dataclass
class PlaceResult:
    changed: list[Path] = field(default_factory=list)   # files whose bytes changed
    assets: list[Path] = field(default_factory=list)    # every asset the blocks use
    blocks: list[str] = field(default_factory=list)     # "page#id" placed
    skipped: list[str] = field(default_factory=list)    # blocks left as they were, and why


def _inside(root: Path, target: Path, what: str) -> Path:
    """``target`` resolved (through any symlink) and required to stay inside ``root``."""
    resolved = target.resolve()
    if resolved != root and root not in resolved.parents:
        how = "is a symlink that leaves" if target.is_symlink() or target.parent.is_symlink() else "is outside"
        raise PlaceError(f"{target}: {what} {how} the wiki {root}; refusing to write there")
    return resolved


def wiki_pages(wiki: Path) -> list[Path]:
    """Markdown pages of the wiki (not under assets/), sorted; each must stay inside it."""
    root = wiki.resolve()
    pages = []
    for page in sorted(wiki.rglob("*.md")):
        rel = page.relative_to(wiki)
        if rel.parts[0] == "assets":
            continue
        _inside(root, page, "page")
        pages.append(page)
    return pages


def display_path(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` when inside it, else absolute."""
    p = path.resolve()
    try:
        return str(p.relative_to(base.resolve()))
    except ValueError:
        return str(p)


def checkin_ref(checkin: Checkin, wiki: Path) -> str:
    """How blocks name their check-in: relative to the wiki's parent folder (the project the
    wiki belongs to) when inside it, else absolute."""
    return display_path(checkin.path, wiki.parent)


def resolve_checkin_ref(ref: str, wiki: Path) -> Path:
    """The folder a block's ``checkin=`` names (see :func:`checkin_ref`)."""
    p = Path(urllib.parse.unquote(ref))
    return p if p.is_absolute() else wiki.parent / p


def _verdicts(checkin: Checkin) -> dict[str, Verdict]:
    return {v.claim_id: v for v in (checkin.verdicts or ())}


def _plan_block(checkin: Checkin, block: Block, wiki: Path, prov: dict[str, Json],
                verdicts: dict[str, Verdict], assets: dict[Path, tuple[bytes, Path]]) -> str:
    mine: dict[Path, tuple[bytes, Path]] = {}  # joins ``assets`` only if the whole block can be filled
    for fig in block.figures:
        f = checkin.figure(fig)
        if f is None or f.png is None:
            have = ", ".join(x.name for x in checkin.figures if x.png is not None) or "none"
            raise BlockUnfilled(f"{block.where}: figure '{fig}' is not in check-in {checkin.path} (it has: {have})")
        target = wiki / "assets" / check_name(asset_name(checkin.experiment, fig), block.where, "asset")
        mine[target] = (f.png.read_bytes(), f.png)
    missing = [m for m in block.metrics if m not in checkin.metric_names]
    if missing:
        raise BlockUnfilled(f"{block.where}: metric(s) {', '.join(missing)} not in {checkin.path / 'metrics.json'}")
    unknown = [v for v in block.variants if v not in checkin.variants]
    if unknown:
        raise BlockUnfilled(f"{block.where}: variant(s) {', '.join(unknown)} not in check-in {checkin.path}")
    if block.claims and checkin.verdicts is None:
        raise BlockUnfilled(f"{block.where}: asks for claim verdicts but {checkin.path / 'verdicts.json'} is missing; run `checkin adjudicate` first")
    absent = [c for c in block.claims if c not in verdicts]
    if absent:
        raise BlockUnfilled(f"{block.where}: claim(s) {', '.join(absent)} not adjudicated in {checkin.path / 'verdicts.json'}")
    assets.update(mine)
    assets_rel = os.path.relpath(wiki / "assets", block.page.parent).replace(os.sep, "/")
    return render_body(checkin, block, assets_rel=assets_rel, prov=prov, verdicts=verdicts)


def _sidecar(asset: Path, data: bytes, prov: dict[str, Json], figure_png: str) -> bytes:
    doc = {"asset": asset.name, "sha256": sha256_bytes(data), "source": figure_png, **prov}
    return (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode()


def place(checkin_dir: Path, *, wiki_dir: Path) -> PlaceResult:
    """Place a check-in's evidence in the wiki (see the module docstring).

    Args:
        checkin_dir: the folder holding the check-in's manifest.json.
        wiki_dir: the wiki folder (the command line's default: the project's ``wiki/``).

    Returns:
        :class:`PlaceResult`: the files whose bytes changed, the assets used, the blocks placed.

    A block asking for something the check-in lacks (a check-in of a subset of the
    variants, say) is left as it was and listed in ``PlaceResult.skipped``; wiki-check then
    reports it as placed from an older check-in.

    Raises:
        PartialCheckin: the check-in is partial; nothing is written.
        PlaceError / EvidenceError / ContractError: a malformed marker or a path that
            would leave the wiki; raised before anything is written.
    """
    checkin = load_checkin(checkin_dir)
    wiki = Path(wiki_dir)
    if not wiki.is_dir():
        raise PlaceError(f"{wiki}: wiki folder not found")
    if checkin.manifest.partial:
        raise PartialCheckin(f"{checkin.path}: a partial check-in ({checkin.manifest.problems[0]}"
                             f"{f'; +{len(checkin.manifest.problems) - 1} more' if len(checkin.manifest.problems) > 1 else ''}): "
                             "its evidence never replaces the wiki's")
    root = wiki.resolve()
    assets_dir = wiki / "assets"
    _inside(root, assets_dir, "assets folder")
    ref = checkin_ref(checkin, wiki)
    prov = provenance(checkin, ref)
    # a template inside the project the wiki belongs to named relative to it (a team's wiki never
    # carries the path of the machine that ran the nightly); a relative name stays as recorded
    template = dict(checkin.manifest.template.to_dict())
    if Path(str(template["path"])).is_absolute():
        template["path"] = display_path(Path(str(template["path"])), wiki.parent)
    prov["template"] = template
    prov_block = {**prov, "checkin_quoted": urllib.parse.quote(ref, safe="/._-+")}
    verdicts = _verdicts(checkin)
    result = PlaceResult()
    with file_lock(assets_dir / LOCK_NAME):
        writes: dict[Path, bytes] = {}
        assets: dict[Path, tuple[bytes, Path]] = {}
        for page in wiki_pages(wiki):
            text = page.read_text(encoding="utf-8")
            blocks = parse_page(page, text)
            result.skipped.extend(f"{page}:{line}: {message}" for line, _, message in fence_problems(text))
            bodies = {}
            for block in blocks:
                if block.experiment and block.experiment != checkin.experiment:
                    continue
                try:
                    bodies[block.begin] = _plan_block(checkin, block, wiki, prov_block, verdicts, assets)
                except BlockUnfilled as err:  # left as it was; wiki-check reports it as stale
                    result.skipped.append(str(err))
                    continue
                result.blocks.append(f"{page.relative_to(wiki)}#{block.id}")
            if bodies:
                new = replace_bodies(text, bodies).encode("utf-8")
                writes[page] = new
        for asset, (data, source) in assets.items():
            writes[asset] = data
            writes[asset.with_name(asset.name + ".json")] = _sidecar(asset, data, prov, display_path(source, wiki.parent))
            result.assets.append(asset)
        for target in writes:  # every target checked before the first byte is written
            _inside(root, target, "target")
        for target in writes:  # under the wiki lock: temp files of a killed placement are stale
            clear_stale_temps(target)
        changed = {t: d for t, d in writes.items()
                   if not (t.is_file() and not t.is_symlink() and t.read_bytes() == d)}
        # all staged before any is renamed in: a full disk leaves the whole wiki as it was
        result.changed.extend(atomic_write_many(changed))
    return result


def pages_placed_from(checkin_dir: Path, wiki: Path) -> list[Path]:
    """The wiki's pages holding an evidence block placed from the check-in ``checkin_dir`` (its
    provenance marker names that folder): what the check-in's HTML page links to."""
    if not wiki.is_dir():
        return []
    target = Path(checkin_dir).resolve()
    found = []
    for page in wiki_pages(wiki):
        try:
            text = page.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        for m in PROVENANCE_RE.finditer(text):
            ref = parse_attrs(m.group("attrs")).get("checkin")
            if ref and resolve_checkin_ref(ref, wiki).resolve() == target:
                found.append(page)
                break
    return found
