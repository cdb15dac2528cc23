"""A new project's wiki starts from the demo's pages with every evidence block empty: evidence
the repository's own nightlies placed names check-ins and assets a new project does not have
(an installed tool's first nightly failed its wiki-check on the pick-and-place block's links)."""
from __future__ import annotations

from pathlib import Path

from analysis.cli.demo import seed_wiki
from analysis.report.evidence import cleared, parse_page
from analysis.resources import DEMO_WIKI


def test_the_seeded_pages_keep_their_prose_and_blocks_but_no_evidence(tmp_path: Path) -> None:
    shipped = sorted(DEMO_WIKI.glob("*.md"))
    placed = [b for p in shipped for b in parse_page(p, p.read_text()) if b.body.strip()]
    assert placed, "the shipped pages carry placed evidence (the case this guards)"
    seed_wiki(tmp_path / "wiki")
    for page in shipped:
        new = (tmp_path / "wiki" / page.name).read_text()
        before, after = parse_page(page, page.read_text()), parse_page(page, new)
        assert [(b.id, b.figures, b.metrics, b.variants, b.claims, b.experiment) for b in after] == \
               [(b.id, b.figures, b.metrics, b.variants, b.claims, b.experiment) for b in before]
        assert all(b.body == "" and b.end == b.begin + 1 for b in after)
        lines = page.read_text().splitlines()
        outside = [line for n, line in enumerate(lines, start=1) if not any(b.begin < n < b.end for b in before)]
        assert new.splitlines() == outside  # the prose and the markers are the page's, line for line
    assert list((tmp_path / "wiki" / "assets").iterdir()) == []


def test_cleared_is_idempotent_and_leaves_a_page_without_blocks_alone() -> None:
    text = "# T\n\nprose\n<!-- evidence:begin id=a metrics=m -->\nold\n\nlines\n<!-- evidence:end -->\nend\n"
    once = cleared(Path("t.md"), text)
    assert once == "# T\n\nprose\n<!-- evidence:begin id=a metrics=m -->\n<!-- evidence:end -->\nend\n"
    assert cleared(Path("t.md"), once) == once
    assert cleared(Path("t.md"), "# no blocks\n") == "# no blocks\n"
