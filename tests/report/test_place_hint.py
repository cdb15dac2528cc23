"""`checkin place` on a wiki with no evidence block for the check-in says how to add one and
exits 1 (issue 23: it said "placed 0 evidence block(s)", exit 0, no hint)."""
from __future__ import annotations

from pathlib import Path

from analysis import cli
from analysis.contract.folder import load_checkin
from analysis.report.evidence import parse_page


def test_a_wiki_without_blocks_gets_a_block_to_paste(checkin_dir: Path, tmp_path: Path, capsys) -> None:
    wiki = tmp_path / "wiki"
    wiki.mkdir()
    (wiki / "notes.md").write_text("# Notes\n\nNo evidence block here.\n")
    assert cli.main(["place", str(checkin_dir), "--wiki", str(wiki)]) == 1
    err = capsys.readouterr().err
    assert "no evidence block" in err and "docs/wiki.md" in err
    pasted = "\n".join(line.strip() for line in err.splitlines() if "<!-- evidence:" in line)
    checkin = load_checkin(checkin_dir)
    m = checkin.manifest
    page = wiki / "notes.md"
    page.write_text(page.read_text() + "\n" + pasted + "\n")
    (block,) = parse_page(page, page.read_text())
    assert block.experiment == m.experiment and block.metrics and set(block.metrics) <= set(checkin.metric_names)
    assert block.figures and block.figures[0] in {f.name for f in m.figures}
    assert cli.main(["place", str(checkin_dir), "--wiki", str(wiki)]) == 0  # the pasted block places
    assert "placed 1 evidence block(s)" in capsys.readouterr().out
