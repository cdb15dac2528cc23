"""``--junit`` and ``--summary``: the JUnit file follows the published JUnit schemas (Jenkins' xUnit
plugin's and the Apache Ant one, tests/data/junit/), each claim a test case with the outcome its
verdict means; the Markdown summary renders (CommonMark + GFM tables, as GitHub does) with every
name as text."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import pytest
import xmlschema
from markdown_it import MarkdownIt
from pagekit import HOSTILE_NAMES, DemoWorld

from analysis import cli
from analysis.contract.folder import load_checkin
from analysis.publish.html import visible
from analysis.publish.junit import junit_xml
from analysis.publish.summary import md, summary_markdown

SCHEMAS = Path(__file__).parents[1] / "data" / "junit"


@pytest.fixture(scope="module")
def schemas() -> list[xmlschema.XMLSchema]:
    return [xmlschema.XMLSchema(str(SCHEMAS / name)) for name in ("jenkins-xunit-junit-10.xsd", "windyroad-JUnit.xsd")]


def _cases(doc: bytes) -> dict[str, ET.Element]:
    root = ET.fromstring(doc)
    (suite,) = root.findall("testsuite")
    return {c.get("name"): c for c in suite.findall("testcase")}


def test_the_nightly_junit_file_follows_both_schemas(demo_world: DemoWorld, schemas: list[xmlschema.XMLSchema]) -> None:
    for schema in schemas:
        schema.validate(str(demo_world.junit))
    checkin = load_checkin(demo_world.checkin)
    verdicts = checkin.verdicts or ()
    cases = _cases(demo_world.junit.read_bytes())
    assert list(cases) == [v.claim_id for v in verdicts]
    for v in verdicts:
        children = [c.tag for c in cases[v.claim_id]]
        assert children == {"REJECT": ["failure"], "INCONCLUSIVE": ["skipped"], "ACCEPT": []}[v.verdict]
        if children:
            assert cases[v.claim_id][0].get("message") == v.reasons[0]
    suite = ET.fromstring(demo_world.junit.read_bytes()).find("testsuite")
    assert suite.get("tests") == str(len(verdicts))
    assert suite.get("failures") == str(sum(v.verdict == "REJECT" for v in verdicts))
    assert suite.get("skipped") == str(sum(v.verdict == "INCONCLUSIVE" for v in verdicts))


def test_each_verdict_is_its_junit_outcome(demo_world: DemoWorld, schemas: list[xmlschema.XMLSchema]) -> None:
    checkin = load_checkin(demo_world.checkin)
    base = (checkin.verdicts or ())[0]
    verdicts = [replace(base, claim_id=f"claim_{k}", verdict=k, reasons=(f"why {k}", "and more"))
                for k in ("REJECT", "INCONCLUSIVE", "ACCEPT")]
    doc = junit_xml(checkin, verdicts)
    for schema in schemas:
        schema.validate(doc.decode())
    cases = _cases(doc)
    assert [(c.tag, c.get("message"), c.get("type")) for c in cases["claim_REJECT"]] == [("failure", "why REJECT", "REJECT")]
    assert [(c.tag, c.get("message")) for c in cases["claim_INCONCLUSIVE"]] == [("skipped", "why INCONCLUSIVE")]
    assert list(cases["claim_ACCEPT"]) == []
    assert "and more" in cases["claim_REJECT"][0].text


def test_the_schemas_refuse_a_broken_file(schemas: list[xmlschema.XMLSchema], demo_world: DemoWorld) -> None:
    doc = demo_world.junit.read_text().replace(' tests="', ' tests_removed="', 1)
    for schema in schemas:
        assert not schema.is_valid(doc)


def test_hostile_names_make_valid_junit(hostile_checkin: Path, schemas: list[xmlschema.XMLSchema], tmp_path: Path) -> None:
    out = tmp_path / "claims.xml"
    assert cli.main(["adjudicate", str(hostile_checkin), "--junit", str(out)]) in (0, 1)
    for schema in schemas:
        schema.validate(str(out))
    checkin = load_checkin(hostile_checkin)
    failures = [c.find("failure") for c in _cases(out.read_bytes()).values()]
    texts = "\n".join(f.text or "" for f in failures if f is not None)
    for name in HOSTILE_NAMES:  # XML keeps tabs and line breaks; other control characters show as escapes
        assert visible(name, prose=True) in texts, name[:40]
    assert len(failures) == len(checkin.verdicts or ())


def _rendered(markdown: str) -> str:
    return MarkdownIt("commonmark").enable("table").render(markdown)


def test_the_summary_renders_with_its_tables_and_link(demo_world: DemoWorld) -> None:
    text = demo_world.summary.read_text()
    html = _rendered(text)
    checkin = load_checkin(demo_world.checkin)
    assert html.count("<table>") == 2  # the verdicts and the headline numbers
    for v in checkin.verdicts or ():
        assert f"<td>{v.claim_id}</td>" in html
    link = demo_world.page.relative_to(demo_world.summary.parent.parent)
    assert f'href="../{link}"' in html
    rows = [line for line in text.splitlines() if line.startswith("| ") and "<br>" in line]
    assert len(rows) == len(checkin.variants) - 1  # every variant but the incumbent has its changes
    assert "### Tonight in the history" in text


def test_the_summary_prints_every_name_literally(hostile_checkin: Path) -> None:
    checkin = load_checkin(hostile_checkin)
    html = _rendered(summary_markdown(checkin, checkin.verdicts or ()))
    assert "<img" not in html and "<script" not in html and "<b>" not in html
    for name in HOSTILE_NAMES[:4]:  # the 5,000-character one is cut in the tables (start and end kept)
        shown = visible(" ".join(name.replace("\t", " ").split("\n")))
        escaped = shown.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
        assert escaped in html, name


def test_md_escapes_what_markdown_would_read() -> None:
    assert _rendered(md("**a** _b_ `c` [d](e) | f ~~g~~ <i>h</i>")) == \
        "<p>**a** _b_ `c` [d](e) | f ~~g~~ &lt;i&gt;h&lt;/i&gt;</p>\n"
    assert md("x" * 100, 20) == "x" * 14 + "…" + "x" * 5
