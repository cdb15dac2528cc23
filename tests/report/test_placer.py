"""Wiki placement (idempotent, confined to wiki/) and the wiki check."""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from analysis import cli
from analysis.contract.folder import load_checkin
from analysis.report.claims import adjudicate
from analysis.report.evidence import EvidenceError, parse_page
from analysis.report.placer import PlaceError, place
from analysis.report.wiki_check import check_wiki

PAGE = """# Onset footgun

Prose with a number 0.178 that is not evidence.

<!-- evidence:begin id=onset figures=s_min_J_overlay,tracking_overlay metrics=pe_p99,s_min_J_frac_below,coverage variants=incumbent,low_onset,damping_seeds claims=low_onset_beats_incumbent -->
stale hand-written text
<!-- evidence:end -->

Tail text stays.
"""


def _wiki(tmp_path: Path, page: str = PAGE) -> Path:
    wiki = tmp_path / "wiki"
    (wiki / "concepts").mkdir(parents=True)
    (wiki / "concepts" / "onset.md").write_text(page)
    (wiki / "README.md").write_text("# Wiki\n\n```\n<!-- evidence:begin id=example figures=../../etc -->\n<!-- evidence:end -->\n```\n")
    return wiki


def _tree(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file() and p.name != ".lock"}


def test_the_placed_provenance_names_the_template_inside_the_project_relative_to_it(checkin_dir: Path,
                                                                                   tmp_path: Path) -> None:
    """A team's wiki is committed with their project: its provenance names a template inside the
    project relative to it (the committed demo wiki named /work/wt/<worktree>/... of the machine
    that ran the nightly), one outside it by its absolute path."""
    import shutil

    adjudicate(checkin_dir)
    for i, (inside, named) in enumerate(((True, "templates/t.yaml"), (False, str(tmp_path / "elsewhere" / "t.yaml")))):
        project = tmp_path / f"project{i}"
        template = project / "templates" / "t.yaml" if inside else tmp_path / "elsewhere" / "t.yaml"
        moved = project / "runs" / "c"
        shutil.copytree(checkin_dir, moved)
        manifest = json.loads((moved / "manifest.json").read_text())
        manifest["template"]["path"] = str(template)
        (moved / "manifest.json").write_text(json.dumps(manifest))
        wiki = _wiki(project)
        place(moved, wiki_dir=wiki)
        side = json.loads((wiki / "assets" / "demo--tracking_overlay.png.json").read_text())
        assert side["template"]["path"] == named
        assert f"template `{named}` sha256" in (wiki / "concepts" / "onset.md").read_text()


def test_place_fills_block_and_is_byte_identical_second_time(checkin_dir: Path, tmp_path: Path) -> None:
    adjudicate(checkin_dir)
    wiki = _wiki(tmp_path)
    res = place(checkin_dir, wiki_dir=wiki)
    page = (wiki / "concepts" / "onset.md").read_text()
    assert page.startswith("# Onset footgun\n\nProse with a number 0.178") and page.endswith("\nTail text stays.\n")
    assert "stale hand-written text" not in page
    assert "](../assets/demo--s_min_J_overlay.png)" in page
    # numbers are the metrics' own: damping_seeds is the mean of its five seeds +- the half-width
    # of its 95 % t-interval (scipy's, not the tool's); one run shows as one run
    from scipy import stats

    seeds = [r["value"] for r in json.loads((checkin_dir / "metrics.json").read_text())["records"]
             if r["variant"] == "damping_seeds" and r["metric"] == "pe_p99"]
    ci = stats.ttest_1samp(seeds, 0).confidence_interval(0.95)
    spread = f"{sum(seeds) / len(seeds):.4g} ± {(ci.high - ci.low) / 2:.2g} (5 runs)"
    assert f"| `pe_p99` | m | 0.178 (1 run) | 0.107 (1 run) | {spread} |" in page
    assert "**REJECT**" in page and "coverage" in page
    # assets: byte copies of the check-in's PNGs with a provenance sidecar
    png = wiki / "assets" / "demo--tracking_overlay.png"
    assert png.read_bytes() == (checkin_dir / "figures" / "tracking_overlay.png").read_bytes()
    side = json.loads((wiki / "assets" / "demo--tracking_overlay.png.json").read_text())
    manifest = json.loads((checkin_dir / "manifest.json").read_text())
    assert side["checkin_id"] == "checkin_PM0130" and side["date"] == "2026-12-14"
    assert side["template"]["sha256"] == manifest["template"]["sha256"]
    assert [x["sha256"] for x in side["logs"]] == [x["sha256"] for x in manifest["logs"]]
    assert side["git_commit"] == manifest["git_commit"] and side["sha256"] == hashlib.sha256(png.read_bytes()).hexdigest()
    assert len(res.changed) == 5  # page + 2 assets + 2 sidecars
    before = _tree(wiki)
    again = place(checkin_dir, wiki_dir=wiki)
    assert again.changed == [] and _tree(wiki) == before
    assert (wiki / "README.md").read_text().count("evidence:begin id=example") == 1
    assert check_wiki(wiki) == []
    assert cli.main(["wiki-check", "--wiki", str(wiki)]) == 0


def test_refuses_dotdot_figure_name(checkin_dir: Path, tmp_path: Path) -> None:
    wiki = _wiki(tmp_path, PAGE.replace("figures=s_min_J_overlay,tracking_overlay", "figures=../../escape"))
    with pytest.raises(EvidenceError, match=r"onset.md:5: figure '\.\./\.\./escape'"):
        place(checkin_dir, wiki_dir=wiki)
    assert not (tmp_path / "escape.png").exists() and not list(tmp_path.glob("*escape*"))


def test_refuses_symlinked_asset_leaving_the_wiki(checkin_dir: Path, tmp_path: Path) -> None:
    adjudicate(checkin_dir)
    wiki = _wiki(tmp_path)
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.png"
    victim.write_bytes(b"keep me")
    (wiki / "assets").mkdir()
    os.symlink(victim, wiki / "assets" / "demo--s_min_J_overlay.png")
    page_before = (wiki / "concepts" / "onset.md").read_bytes()
    with pytest.raises(PlaceError, match="symlink that leaves the wiki"):
        place(checkin_dir, wiki_dir=wiki)
    assert victim.read_bytes() == b"keep me"
    assert (wiki / "concepts" / "onset.md").read_bytes() == page_before  # nothing written at all


def test_refuses_symlinked_assets_folder(checkin_dir: Path, tmp_path: Path) -> None:
    adjudicate(checkin_dir)
    wiki = _wiki(tmp_path)
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    os.symlink(outside, wiki / "assets")
    assert cli.main(["place", str(checkin_dir), "--wiki", str(wiki)]) == 2
    assert list(outside.iterdir()) == []


def _snapshot(wiki: Path) -> dict[str, bytes]:
    return {str(p.relative_to(wiki)): p.read_bytes() for p in sorted(wiki.rglob("*")) if p.is_file() and p.name != ".lock"}


def test_a_block_asking_for_what_the_checkin_lacks_is_left_as_it_was(checkin_dir: Path, tmp_path: Path) -> None:
    wiki = _wiki(tmp_path)
    before = _snapshot(wiki)
    res = place(checkin_dir, wiki_dir=wiki)
    assert res.blocks == [] and res.changed == []
    assert any("verdicts.json is missing; run `checkin adjudicate`" in why for why in res.skipped)
    assert _snapshot(wiki) == before
    adjudicate(checkin_dir)
    wiki2 = _wiki(tmp_path / "w2", PAGE.replace("tracking_overlay", "no_such_figure"))
    before = _snapshot(wiki2)
    res = place(checkin_dir, wiki_dir=wiki2)
    assert any("figure 'no_such_figure' is not in check-in" in why for why in res.skipped)
    assert _snapshot(wiki2) == before
    # and wiki-check does not call such a wiki healthy
    assert check_wiki(wiki2)


def test_wiki_check_catches_stale_number_missing_asset_and_orphans(checkin_dir: Path, tmp_path: Path) -> None:
    adjudicate(checkin_dir)
    wiki = _wiki(tmp_path)
    place(checkin_dir, wiki_dir=wiki)
    page = wiki / "concepts" / "onset.md"
    page.write_text(page.read_text().replace("| 0.178 (1 run) | 0.107 (1 run) |", "| 0.178 (1 run) | 0.100 (1 run) |")
                    .replace("**REJECT**", "**ACCEPT**"))
    (wiki / "assets" / "demo--tracking_overlay.png").unlink()
    (wiki / "assets" / "old--thing.png").write_bytes(b"\x89PNG old")
    kinds = {(p.kind, p.path.name) for p in check_wiki(wiki)}
    assert ("stale-number", "onset.md") in kinds and ("stale-verdict", "onset.md") in kinds
    assert ("broken-link", "onset.md") in kinds
    assert ("orphan-sidecar", "demo--tracking_overlay.png.json") in kinds
    assert ("orphan-asset", "old--thing.png") in kinds and ("no-provenance", "old--thing.png") in kinds
    msg = next(str(p) for p in check_wiki(wiki) if p.kind == "stale-number")
    assert "pe_p99 of low_onset reads 0.100 (1 run)" in msg and "0.107 (1 run)" in msg
    assert cli.main(["wiki-check", "--wiki", str(wiki)]) == 1


def test_wiki_check_flags_block_from_an_older_checkin(make_checkin, tmp_path: Path) -> None:
    old = make_checkin(checkin_id="checkin_AM0130", finished="2026-12-14T01:40:00+00:00")
    adjudicate(old)
    wiki = _wiki(tmp_path)
    place(old, wiki_dir=wiki)
    assert check_wiki(wiki) == []
    def better(runs, metrics):
        for m in metrics:
            if m["variant"] == "low_onset" and m["metric"] == "pe_p99":
                m["value"] = 0.101
    new = make_checkin(checkin_id="checkin_PM0130", finished="2026-12-14T13:40:00+00:00", edit=better)
    problems = check_wiki(wiki)
    assert [p.kind for p in problems] == ["stale-block"] and "checkin_PM0130" in problems[0].message
    pinned = {p.kind for p in check_wiki(wiki, checkin_dir=new)}
    assert pinned == {"stale-block", "stale-number", "stale-verdict"}  # new is not adjudicated yet
    adjudicate(new)
    assert {p.kind for p in check_wiki(wiki, checkin_dir=new)} == {"stale-block", "stale-number"}
    place(new, wiki_dir=wiki)
    assert check_wiki(wiki) == []


def test_marker_errors_name_page_and_line(tmp_path: Path) -> None:
    p = tmp_path / "x.md"
    with pytest.raises(EvidenceError, match=r"x.md:2: evidence:begin without evidence:end"):
        parse_page(p, "a\n<!-- evidence:begin id=a -->\n")
    with pytest.raises(EvidenceError, match=r"x.md:1: unknown evidence attribute\(s\) figure"):
        parse_page(p, "<!-- evidence:begin id=a figure=x -->\n<!-- evidence:end -->\n")
    blocks = parse_page(p, "```\n<!-- evidence:begin id=doc -->\n```\n<!-- evidence:begin id=b metrics=m1,m2 -->\nx\n<!-- evidence:end -->\n")
    assert [(b.id, b.begin, b.end, b.metrics) for b in blocks] == [("b", 4, 6, ("m1", "m2"))]


def test_checkin_loader_is_used_for_wiki_numbers(checkin_dir: Path) -> None:
    c = load_checkin(checkin_dir)
    assert c.mean("low_onset", "pe_p99") == pytest.approx(0.107)
    assert c.variants[0] == "incumbent"


def test_hostile_variant_name_cannot_break_the_block(make_checkin, tmp_path: Path) -> None:
    from .conftest import BASE_VARIANTS

    evil = "a|b <!-- evidence:end --> `x`"
    folder = make_checkin(variants={"incumbent": BASE_VARIANTS["incumbent"], evil: BASE_VARIANTS["low_onset"]},
                          claims="claims: []\n")
    wiki = _wiki(tmp_path, "# P\n<!-- evidence:begin id=x metrics=pe_p99,coverage -->\n<!-- evidence:end -->\ntail\n")
    place(folder, wiki_dir=wiki)
    text = (wiki / "concepts" / "onset.md").read_text()
    blocks = parse_page(wiki / "concepts" / "onset.md", text)
    assert len(blocks) == 1 and text.endswith("<!-- evidence:end -->\ntail\n")
    assert "| `pe_p99` | m | 0.178 (1 run) | 0.107 (1 run) |" in text
    assert check_wiki(wiki) == []


def test_pinned_check_leaves_other_experiments_blocks_to_their_own_checkin(make_checkin, tmp_path: Path) -> None:
    a = make_checkin()
    b = make_checkin(experiment="other", checkin_id="checkin_PM0200")
    adjudicate(a)
    page = PAGE.replace("claims=low_onset_beats_incumbent -->", "claims=low_onset_beats_incumbent experiment=demo -->")
    page += "\n<!-- evidence:begin id=o metrics=pe_p99 experiment=other -->\n<!-- evidence:end -->\n"
    wiki = _wiki(tmp_path, page)
    place(a, wiki_dir=wiki)
    res_b = place(b, wiki_dir=wiki)
    assert res_b.blocks == ["concepts/onset.md#o"]
    assert check_wiki(wiki, checkin_dir=b) == [] and check_wiki(wiki, checkin_dir=a) == []


def test_seeded_values_show_their_spread_and_claims_what_they_need(make_checkin, tmp_path: Path) -> None:
    """Several seeds: each cell is the mean +- its interval's half-width with the run count; each
    claim line ends with what an undecided claim needs; wiki-check compares those same cells
    (a changed spread is stale) and reads two claim lines in a block as two."""
    from scipy import stats

    from .conftest import BASE_VARIANTS, claims_on, seeded

    variants = {"incumbent": seeded("incumbent", offsets=(0.0,) * 5), "gentle": seeded("gentle"),
                "damping_seeds": BASE_VARIANTS["damping_seeds"]}
    folder = make_checkin(variants=variants, claims=claims_on(variants))
    adjudicate(folder)
    page = PAGE.replace("variants=incumbent,low_onset,damping_seeds claims=low_onset_beats_incumbent",
                        "variants=incumbent,gentle,damping_seeds claims=gentle_gain,damping_helps")
    wiki = _wiki(tmp_path, page)
    place(folder, wiki_dir=wiki)
    text = (wiki / "concepts" / "onset.md").read_text()
    values = [s["pe_p99"] for s in variants["gentle"]["seeds"]]
    ci = stats.ttest_1samp(values, 0).confidence_interval(0.95)
    assert f"| `pe_p99` | m | 0.178 ± 0 (5 runs) | {sum(values) / 5:.4g} ± {(ci.high - ci.low) / 2:.2g} (5 runs) |" in text
    gentle = next(x for x in text.splitlines() if x.startswith("- claim `gentle_gain`"))
    damping = next(x for x in text.splitlines() if x.startswith("- claim `damping_helps`"))
    assert "**ACCEPT**" in gentle and "**INCONCLUSIVE**" in damping
    assert damping.endswith("runs per side would likely decide it*")
    assert check_wiki(wiki) == []
    path = wiki / "concepts" / "onset.md"
    path.write_text(text.replace(f"± {(ci.high - ci.low) / 2:.2g} (5 runs)", "± 0.0001 (5 runs)", 1))
    assert [p.kind for p in check_wiki(wiki)] == ["stale-number"]
