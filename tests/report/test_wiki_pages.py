"""The repository's own wiki pages and the thin validation entry scripts."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from analysis.provenance import REPO_ROOT
from analysis.report.evidence import parse_page
from analysis.report.placer import wiki_pages

WIKI = REPO_ROOT / "wiki"
TEMPLATES = REPO_ROOT / "analysis_YAMLs" / "templates"


def test_every_concept_page_has_an_evidence_block() -> None:
    pages = {p.name: parse_page(p, p.read_text()) for p in wiki_pages(WIKI)}
    for name in ("com_vs_base.md", "tikhonov_sites.md", "witnesses.md", "onset_footgun.md", "pickplace.md"):
        assert pages[name], f"{name} has no evidence block"
    assert pages["README.md"] == []  # the syntax example sits in a code fence


def test_blocks_ask_only_for_what_their_experiments_template_makes() -> None:
    from analysis.schema.template import load_template

    templates = {t.experiment: t for t in (load_template(p) for p in TEMPLATES.glob("*.yaml"))}
    assert set(templates) == {"demo_inspection", "demo_pickplace"}
    for page in wiki_pages(WIKI):
        for b in parse_page(page, page.read_text()):
            assert b.experiment in templates, b.where
            template = templates[b.experiment]
            claim_ids = {c.id for c in template.claims}
            assert set(b.figures) <= set(template.figures), b.where
            assert set(b.metrics) <= set(template.metrics), b.where
            assert set(b.claims) <= claim_ids, b.where


def test_validation_scripts_wire_the_cli(tmp_path: Path) -> None:
    wiki = tmp_path / "wiki"
    wiki.mkdir()
    (wiki / "p.md").write_text("![x](assets/missing.png)\n")
    run = subprocess.run([sys.executable, str(REPO_ROOT / "validation" / "wiki_check.py"), "--wiki", str(wiki)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1 and "broken-link" in run.stdout and "missing.png" in run.stdout
    run = subprocess.run([sys.executable, str(REPO_ROOT / "validation" / "place_wiki_evidence.py"), str(tmp_path / "none")],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "none" in run.stderr and "Traceback" not in run.stderr
