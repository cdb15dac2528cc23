"""The check-in page without a browser: valid HTML (a spec parser, strict), what it holds equals
what the logs and the contract say (computed here independently), and it is rebuilt from the
folder alone."""
from __future__ import annotations

import base64
import hashlib
import html
import json
import os
import re
import shutil
from pathlib import Path

import html5lib
import numpy as np
import pytest
from pagekit import HOSTILE_NAMES, SHOWN_CONTROL_NAME, DemoWorld, page_data

from analysis import cli, open_log
from analysis.contract.folder import load_checkin
from analysis.contract.records import ContractError
from analysis.contract.traces import FigureTraces, load_traces
from analysis.fsutil import fs_text
from analysis.publish.html import PublishError, csp_hash, script_json, visible
from analysis.publish.page import PAGE, build_context, default_links, write_page
from analysis.schema.template import load_template

#: The page's budget at the campaign's scale (bench/bench_page.py measures it); the demo's is far below.
MAX_PAGE_BYTES = 5 * 1024 * 1024


def _parse_strict(path: Path) -> None:
    """html5lib (the WHATWG parsing algorithm) in strict mode: any parse error raises."""
    html5lib.HTMLParser(strict=True, namespaceHTMLElements=False).parse(path.read_bytes())



def _floats(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


def test_the_pages_are_valid_html(demo_world: DemoWorld, hostile_checkin: Path) -> None:
    for page in (demo_world.page, demo_world.history_index, hostile_checkin / PAGE):
        _parse_strict(page)


def test_the_strict_parser_fails_a_broken_page(tmp_path: Path) -> None:
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><head><title>x</title></head><body><p>a\x01b</p></body></html>")
    with pytest.raises(html5lib.html5parser.ParseError):
        _parse_strict(bad)


def test_the_page_is_one_file_that_needs_no_network(demo_world: DemoWorld) -> None:
    text = demo_world.page.read_text(encoding="utf-8")
    assert demo_world.page.stat().st_size < MAX_PAGE_BYTES
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=\"(https?:)?//", text)  # nothing fetched
    assert "<link" not in text
    # only the inline script and style elements the policy names run
    policy = html.unescape(re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', text).group(1))
    scripts = re.findall(r"<script>(.*?)</script>", text, re.S)
    styles = re.findall(r"<style>(.*?)</style>", text, re.S)
    assert len(scripts) == 2 and len(styles) == 1
    for body in (*scripts, *styles):
        assert csp_hash(body) in policy
    assert "unsafe-inline" not in policy and "default-src 'none'" in policy
    vendored = (Path(__file__).parents[2] / "templates" / "vendor" / "uplot" / "uPlot.iife.min.js").read_text()
    assert scripts[0] == vendored


def test_the_bands_keep_every_extreme_of_the_logged_samples_and_name_its_seed(demo_world: DemoWorld) -> None:
    """Independently of the tool's thinning: the page's band of each variant reaches the lowest
    and the highest sample any of its runs logged (read here with open_log and numpy), and
    names the run and seed that logged the lowest."""
    checkin = load_checkin(demo_world.checkin)
    template = load_template(checkin.path / "template.yaml")
    fig = next(f for f in page_data(demo_world.page)["figures"] if f["name"] == "s_min_J")
    spec = template.signals[template.figures["s_min_J"].signal]
    assert len(fig["bands"]) == 9
    for band in fig["bands"]:
        logged = []
        for run_id in band["runs"]:
            with open_log(checkin.run(run_id).log) as log:
                logged.append(np.asarray(log.arrays(spec.topic, [spec.field])[spec.field], dtype=float))
        lo, hi = _floats(band["lo"]), _floats(band["hi"])
        assert np.nanmin(lo) == pytest.approx(min(y.min() for y in logged), rel=1e-6)
        assert np.nanmax(hi) == pytest.approx(max(y.max() for y in logged), rel=1e-6)
        lowest = int(np.argmin([y.min() for y in logged]))
        which = int(np.frombuffer(base64.b64decode(band["lo_run"]), dtype="<i2")[int(np.nanargmin(lo))])
        assert which == lowest
        assert band["seeds"][which] == str(checkin.run(band["runs"][lowest]).seed)
        assert len(band["runs"]) == 2


def test_the_headline_table_is_the_mean_of_the_usable_runs(demo_world: DemoWorld) -> None:
    checkin = load_checkin(demo_world.checkin)
    table = build_context(checkin, default_links(checkin))["headline"]
    by_variant = {r["variant"]: r for r in table["rows"]}
    for i, col in enumerate(table["columns"]):
        for variant, row in by_variant.items():
            values = [m.value for m in checkin.metrics if m.variant == variant and m.metric == col["metric"]
                      and m.value is not None and np.isfinite(m.value)]
            assert row["cells"][i]["n"] == len(values)
            if values:
                assert row["cells"][i]["sort"] == pytest.approx(float(np.mean(values)), rel=1e-12)
    assert list(by_variant)[0] == checkin.incumbent


def test_report_html_rebuilds_the_page_from_the_folder_alone(demo_world: DemoWorld, tmp_path: Path) -> None:
    copy = tmp_path / "logs_Dec14_26" / "demo_inspection" / "run" / demo_world.checkin.name
    shutil.copytree(demo_world.checkin, copy)
    (copy / PAGE).unlink()
    assert cli.main(["report", str(copy), "--no-pdf", "--html"]) == 0
    rebuilt, original = page_data(copy / PAGE), page_data(demo_world.page)
    assert rebuilt == original  # the same figures and distributions, byte for byte in the data


def test_a_checkin_without_figures_says_so(demo_world: DemoWorld, tmp_path: Path) -> None:
    folder = tmp_path / "checkin_PM0100"
    shutil.copytree(demo_world.checkin, folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["figures"] = []
    (folder / "manifest.json").write_text(json.dumps(manifest))
    page = write_page(folder)
    text = page.read_text()
    assert "This check-in has no figures" in text
    _parse_strict(page)


def test_a_checkin_written_before_the_page_shows_its_pngs(demo_world: DemoWorld, tmp_path: Path) -> None:
    folder = tmp_path / "checkin_PM0100"
    shutil.copytree(demo_world.checkin, folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    for f in manifest["figures"]:
        f.pop("data", None)
        f.pop("sha256_data", None)
    (folder / "manifest.json").write_text(json.dumps(manifest))
    text = write_page(folder).read_text()
    assert text.count("No interactive plot: this check-in was written before the page") == 6
    assert text.count('src="data:image/png;base64,') >= 6


def test_a_damaged_figure_data_file_is_refused_with_its_name(demo_world: DemoWorld, tmp_path: Path) -> None:
    folder = tmp_path / "checkin_PM0100"
    shutil.copytree(demo_world.checkin, folder)
    data = folder / "figures" / "s_min_J.json"
    doc = json.loads(data.read_text())
    doc["bands"][0]["lo"] = doc["bands"][0]["lo"][:-8]  # a truncated array
    data.write_text(json.dumps(doc))
    with pytest.raises(ContractError, match="s_min_J.json"):  # the manifest's hash says it changed
        load_checkin(folder)
    with pytest.raises(ContractError, match=r"bands\[0\]\.lo: expected 1000 values"):
        load_traces(data)
    doc["cells"] = 10**9
    data.write_text(json.dumps(doc))
    with pytest.raises(ContractError, match="cells: 1000000000 is outside"):
        load_traces(data)


def test_figure_traces_round_trip(demo_world: DemoWorld) -> None:
    checkin = load_checkin(demo_world.checkin)
    fig = next(f for f in checkin.figures if f.data is not None)
    traces = load_traces(fig.data)
    again = FigureTraces.from_dict(json.loads(json.dumps(traces.to_dict())), "again")
    assert again.to_dict() == traces.to_dict()
    assert traces.cells == len(traces.t_s) == 1000
    assert traces.t_s[0] == pytest.approx(traces.t0 + (traces.t1 - traces.t0) / 2000)


def test_script_json_cannot_end_its_script() -> None:
    text = str(script_json({"a": "</script><!-- \u2028 & >", "b\x01": ["x\x00"]}))
    assert "<" not in text and ">" not in text and "&" not in text and "\u2028" not in text
    assert json.loads(text) == {"a": "</script><!-- \\u2028 & >", "b\\x01": ["x\\x00"]}


def test_visible_shows_every_character() -> None:
    """Every character that does not show as itself, as its ASCII escape (Python's way of writing
    it); a backslash doubled, so no name reads as another's escape."""
    assert visible("a\x01\x1f\x7f\u0085\ud800\udcff\ufffe b") == r"a\x01\x1f\x7f\u0085\ud800\xff\ufffe b"
    assert visible("line\nbreak\ttab\r") == r"line\nbreak\ttab\r"
    assert visible("line\nbreak", prose=True) == "line\nbreak"
    assert visible("µ Δv 漢字 \U0001F600 a\u00a0b") == "µ Δv 漢字 \U0001F600 a\u00a0b"
    assert visible("abc\u202edef \u200b \U000e0001") == r"abc\u202edef \u200b \U000e0001"  # bidi override, zero width
    # U+0001 and the four characters \x01 never look alike; a byte of a non-UTF-8 file name reads as fs_text writes it
    assert visible("a\x01") == r"a\x01" and visible(r"a\x01") == r"a\\x01"
    assert visible(os.fsdecode(b"low\xffonset")) == fs_text(os.fsdecode(b"low\xffonset")) == r"low\xffonset"
    assert all(visible(chr(c)).isascii() for c in [*range(0x20), 0x7F, *range(0x80, 0xA0)])


def test_the_hostile_names_are_in_the_page_as_text(hostile_checkin: Path) -> None:
    text = (hostile_checkin / PAGE).read_text(encoding="utf-8")
    assert "<img src=x" not in text and "window.__xss=2</script>" not in text.split('id="checkin-data"')[0]
    assert "&lt;img src=x onerror=&#34;window.__xss=1;alert(1)&#34;&gt;" in text
    names = {b["variant"] for f in page_data(hostile_checkin / PAGE)["figures"] for b in f["bands"]}
    assert names == {"incumbent", *map(visible, HOSTILE_NAMES)}
    assert SHOWN_CONTROL_NAME in names and max(len(n) for n in names) == 5000
    # the escapes are in the HTML as text: no control character (HTML forbids them), no picture of one
    assert html.escape(SHOWN_CONTROL_NAME, quote=False) in text
    assert not re.search("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f\u2400-\u243f]", text)


def test_a_missing_page_template_is_one_clear_error(demo_world: DemoWorld, tmp_path: Path, monkeypatch) -> None:
    from analysis.publish import html as publish_html

    monkeypatch.setattr(publish_html, "TEMPLATES_DIR", tmp_path)
    with pytest.raises(PublishError, match="page.js|uPlot"):
        write_page(demo_world.checkin)


def test_the_vendored_library_is_the_package_as_recorded() -> None:
    vendor = Path(__file__).parents[2] / "templates" / "vendor"
    readme = (vendor / "README.md").read_text()
    for line in re.findall(r"^([0-9a-f]{64})  (\S+)$", readme, re.M):
        digest, name = line
        assert hashlib.sha256((vendor / name).read_bytes()).hexdigest() == digest, name
    assert "uPlot (v1.6.32)" in (vendor / "uplot" / "uPlot.iife.min.js").read_text()[:80]
    assert "MIT License" in (vendor / "uplot" / "LICENSE").read_text()
