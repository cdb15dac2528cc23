"""The check-in page in a real browser (headless Chromium through Selenium), opened from file://.

It must draw every plot without a console error, and do what a reader clicks for: a legend
click hides a variant, a drag zooms (the axis range changes), hover names the variant and its
seeds, the table sorts. The hostile page shows every name literally and runs none of them.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from pagekit import HOSTILE_NAMES, HOSTILE_TITLE, SHOWN_CONTROL_NAME, SHOWN_TITLE, DemoWorld, open_page, problems, screenshot

from analysis.contract.folder import load_checkin
from analysis.publish.html import visible

#: Pixels of a canvas that are not background: how much a plot drew (JS, so one round trip).
INKED = """
const c = arguments[0]; const g = c.getContext('2d'); const d = g.getImageData(0, 0, c.width, c.height).data;
let n = 0; for (let i = 0; i < d.length; i += 4) { if (d[i + 3] > 0 && (d[i] < 235 || d[i + 1] < 235 || d[i + 2] < 235)) n++; }
return n;"""
#: Pixels of a canvas within 40 (per channel) of one colour.
COLOURED = """
const c = arguments[0]; const [r, g0, b] = arguments[1]; const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
let n = 0; for (let i = 0; i < d.length; i += 4) { if (d[i + 3] > 200 && Math.abs(d[i] - r) < 40 && Math.abs(d[i + 1] - g0) < 40 && Math.abs(d[i + 2] - b) < 40) n++; }
return n;"""


@pytest.fixture
def demo_page(browser: Any, demo_world: DemoWorld) -> Any:
    opened = open_page(browser, demo_world.page)
    assert opened.ready, problems(opened.console)
    assert problems(opened.console) == []
    return browser


def _plot(driver: Any, name: str) -> dict[str, Any]:
    return driver.execute_script("""
        const p = window.checkinPage.plots.find(p => p.name === arguments[0]);
        return {variants: p.variants, min: p.u.scales.x.min, max: p.u.scales.x.max,
                left: p.u.bbox.left / devicePixelRatio, top: p.u.bbox.top / devicePixelRatio,
                width: p.u.bbox.width / devicePixelRatio, height: p.u.bbox.height / devicePixelRatio};""", name)


def test_demo_page_draws_every_plot_without_a_console_error(demo_page: Any, demo_world: DemoWorld, tmp_path: Path) -> None:
    checkin = load_checkin(demo_world.checkin)
    overlays = [f.name for f in checkin.figures if not f.zoom_of and not f.headline]
    drawn = demo_page.execute_script("return window.checkinPage.plots.map(p => p.name)")
    assert drawn == overlays
    frames = demo_page.find_elements("css selector", "figure.plot-frame canvas")
    assert len(frames) == len(overlays)
    for canvas in frames:  # every plot drew lines and bands, not only its axes
        assert demo_page.execute_script(INKED, canvas) > 5000
    panels = demo_page.find_elements("css selector", ".dist-frame canvas")
    assert len(panels) == demo_page.execute_script("return window.checkinPage.dists.length") > 0
    for canvas in panels:
        assert demo_page.execute_script(INKED, canvas) > 1000
    # the verdict cards are the recorded verdicts, in order
    cards = demo_page.find_elements("css selector", "#verdicts article.card")
    assert [c.get_attribute("data-claim") for c in cards] == [v.claim_id for v in checkin.verdicts or ()]
    assert [c.find_element("css selector", ".verdict").text for c in cards] == [v.verdict for v in checkin.verdicts or ()]
    screenshot(demo_page, "page-demo", tmp_path)
    demo_page.execute_script("document.getElementById('figure-s_min_J').scrollIntoView()")
    screenshot(demo_page, "page-demo-s_min_J", tmp_path, height=900)


def test_a_log_axis_draws_its_grid_at_the_decades_only(demo_page: Any) -> None:
    """The minor ticks of a log axis (2 .. 9 x 10^k) are ticks, not grid lines: over several
    decades a line at each reads as grey bands (the PDF: matplotlib's grid on the majors)."""
    axes = demo_page.execute_script("""
        return window.checkinPage.plots.filter(p => p.u.scales.y.distr === 3).map(p => {
          const a = p.u.axes[1], splits = a._splits.filter(v => v != null);
          return {name: p.name, splits: splits, grid: a.grid.filter(p.u, a._splits, 1, a._space, a._incr).filter(v => v != null)};
        });""")
    assert {a["name"] for a in axes} >= {"s_min_J", "s_min_G"}
    for a in axes:
        decades = [v for v in a["splits"] if abs(math.log10(v) - round(math.log10(v))) < 1e-6]
        assert max(a["splits"]) / min(a["splits"]) >= 100, a["name"]   # several decades: the case that banded
        assert len(a["splits"]) > 2 * len(decades), a["name"]          # the minor ticks are there ...
        assert a["grid"] == decades, a["name"]                           # ... but the grid is the decades'


def test_a_legend_click_hides_a_variant(demo_page: Any) -> None:
    variant = "floor_0p010"  # Okabe-Ito orange #E69F00: no other variant near it
    canvas = demo_page.find_element("css selector", "#figure-s_min_J canvas")
    before = demo_page.execute_script(COLOURED, canvas, [0xE6, 0x9F, 0x00])
    assert before > 200
    item = demo_page.find_element("css selector", f'#figure-s_min_J .legend li[data-variant="{variant}"]')
    # sections are content-visibility: auto: let the ones around the legend render (and the layout
    # settle) before clicking, or a section below may still sit on a 900 px placeholder over it
    demo_page.execute_script("arguments[0].scrollIntoView({block: 'center'})", item)
    demo_page.execute_script("return new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    item.click()
    shown = demo_page.execute_script("""
        const p = window.checkinPage.plots.find(p => p.name === 's_min_J');
        return p.groups[arguments[0]].map(k => [0, 1, 2].map(j => p.u.series[p.meta[k].idx + j].show));""", variant)
    assert shown == [[False, False, False]]
    assert "off" in item.get_attribute("class")
    after = demo_page.execute_script(COLOURED, canvas, [0xE6, 0x9F, 0x00])
    assert after < before / 5   # at least 80 % of those pixels are gone with the variant
    item.click()  # and back
    assert demo_page.execute_script(COLOURED, canvas, [0xE6, 0x9F, 0x00]) > before * 0.9


def test_a_drag_zooms_and_double_click_zooms_out(demo_page: Any) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    full = _plot(demo_page, "s_min_J")
    over = demo_page.find_element("css selector", "#figure-s_min_J .u-over")
    width = over.size["width"]
    # Selenium offsets are from the element's centre
    ActionChains(demo_page).move_to_element_with_offset(over, int(-width * 0.2), 0).click_and_hold() \
        .move_by_offset(int(width * 0.3), 0).release().perform()
    zoomed = _plot(demo_page, "s_min_J")
    span = full["max"] - full["min"]
    assert zoomed["max"] - zoomed["min"] == pytest.approx(0.3 * span, rel=0.1)
    assert zoomed["min"] == pytest.approx(full["min"] + 0.3 * span, abs=0.03 * span)
    ActionChains(demo_page).double_click(over).perform()
    back = _plot(demo_page, "s_min_J")
    assert (back["min"], back["max"]) == pytest.approx((full["min"], full["max"]))
    demo_page.find_element("css selector", "#figure-s_min_J button.to-window").click()
    window = _plot(demo_page, "s_min_J")
    spans = demo_page.execute_script("return JSON.parse(document.getElementById('checkin-data').textContent)"
                                     ".figures.find(f => f.name === 's_min_J').spans")
    assert (window["min"], window["max"]) == pytest.approx((spans[0][0], spans[-1][1]))


def test_hover_names_the_variant_its_seeds_the_time_and_the_value(demo_page: Any, demo_world: DemoWorld) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    # where the incumbent's line is farthest from every other variant's, in CSS pixels from the plot's centre
    where = demo_page.execute_script("""
        const p = window.checkinPage.plots.find(p => p.name === 'ee_position_error'); const u = p.u;
        const mine = p.meta[p.groups['incumbent'][0]], others = p.meta.filter(m => m !== mine);
        let best = -1, gap = -1;
        for (let i = 0; i < u.data[0].length; i++) {
          if (mine.mid[i] == null) continue;
          const y = u.valToPos(mine.mid[i], 'y');
          const d = Math.min(...others.map(m => m.mid[i] == null ? Infinity : Math.abs(u.valToPos(m.mid[i], 'y') - y)));
          if (d > gap) { gap = d; best = i; }
        }
        const x = u.valToPos(u.data[0][best], 'x'), y = u.valToPos(mine.mid[best], 'y');
        return {dx: x - u.over.clientWidth / 2, dy: y - u.over.clientHeight / 2, t: u.data[0][best], gap: gap};""")
    assert where["gap"] > 10  # pixels to the nearest other variant
    over = demo_page.find_element("css selector", "#figure-ee_position_error .u-over")
    ActionChains(demo_page).move_to_element_with_offset(over, int(where["dx"]), int(where["dy"])).perform()
    tip = demo_page.find_element("css selector", "#figure-ee_position_error .tooltip")
    assert tip.is_displayed()
    lines = tip.text.splitlines()
    assert lines[0] == "incumbent"
    runs = [r for r in load_checkin(demo_world.checkin).runs if r.variant == "incumbent"]
    assert lines[1] == f"{len(runs)} runs (seeds {', '.join(str(r.seed) for r in runs)}): median"
    assert lines[2].startswith("t = ") and " s, value " in lines[2]
    assert float(lines[2].split("t = ")[1].split(" s")[0]) == pytest.approx(where["t"], abs=0.1)
    assert lines[3].startswith("lowest ") and "(seed " in lines[3]


def test_the_headline_table_sorts_by_a_clicked_column(demo_page: Any) -> None:
    header = demo_page.find_elements("css selector", "#headline-table thead th")[1]
    header.click()
    values = [c.get_attribute("data-value") for c in
              demo_page.find_elements("css selector", "#headline-table tbody tr td:nth-of-type(1)")]
    numbers = [float(v) for v in values if v]
    assert numbers == sorted(numbers) and len(numbers) >= 9


def test_the_history_index_links_the_night(browser: Any, demo_world: DemoWorld) -> None:
    opened = open_page(browser, demo_world.history_index, timeout_s=0.5)  # no script: nothing to wait for
    assert problems(opened.console) == []
    link = browser.find_element("css selector", "table.nights a[href$='index.html']")
    link.click()
    assert Path(browser.current_url.removeprefix("file://")).resolve() == demo_world.page.resolve()


def test_hostile_names_show_literally_and_never_run(browser: Any, hostile_checkin: Path, tmp_path: Path) -> None:
    from selenium.common.exceptions import NoAlertPresentException

    opened = open_page(browser, hostile_checkin / "index.html")
    assert opened.ready and problems(opened.console) == []
    with pytest.raises(NoAlertPresentException):
        browser.switch_to.alert.text  # noqa: B018 - no alert() ran
    assert browser.execute_script("return window.__xss === undefined")
    assert browser.find_elements("css selector", "img[src='x'], main script, figure script") == []
    assert browser.title.startswith(visible(HOSTILE_TITLE))
    assert browser.execute_script("return document.querySelector('h1').textContent") == visible(HOSTILE_TITLE)
    legend = browser.execute_script(
        "return Array.from(document.querySelectorAll('#figure-s_min_J .legend li[data-variant]'), li => li.dataset.variant)")
    rows = browser.execute_script(
        "return Array.from(document.querySelectorAll('#headline-table .variant-name'), e => e.textContent)")
    cards = browser.execute_script(
        "return Array.from(document.querySelectorAll('#verdicts .card .who .name:first-child'), e => e.textContent)")
    for name in HOSTILE_NAMES:
        assert visible(name) in legend, name[:40]
        assert visible(name) in rows, name[:40]
        assert visible(name) in cards, name[:40]
    # the control characters as the escapes a reader sees (hand-written), in every place a name lands
    assert browser.execute_script("return document.querySelector('h1').textContent") == SHOWN_TITLE
    assert SHOWN_CONTROL_NAME in legend and SHOWN_CONTROL_NAME in rows and SHOWN_CONTROL_NAME in cards
    shown = browser.execute_script("return document.body.innerText")
    assert SHOWN_CONTROL_NAME.split(" tab")[0] in shown     # ctl\x01\x07\x1b[31m
    assert not [c for c in shown if (ord(c) < 0x20 and c not in "\n\t") or 0x2400 <= ord(c) <= 0x243F]
    titles = browser.execute_script("return Array.from(document.querySelectorAll('#figure-s_min_J .legend .name'), e => e.title)")
    assert any(t.startswith(SHOWN_CONTROL_NAME) for t in titles)
    assert browser.execute_script(
        "return document.querySelector('#figure-s_min_J .fig-title').textContent") == visible("s_min <img src=x "
                                                                                             "onerror=\"window.__xss=1;alert(1)\">")
    data = json.loads(browser.execute_script("return document.getElementById('checkin-data').textContent"))
    assert {b["variant"] for f in data["figures"] for b in f["bands"]} == {"incumbent", *map(visible, HOSTILE_NAMES)}
    screenshot(browser, "page-hostile", tmp_path, height=1400)


def test_a_page_with_a_console_error_or_a_missing_plot_fails(browser: Any, demo_world: DemoWorld, tmp_path: Path) -> None:
    """What the checks above catch: a page whose script throws (console error, ready never set)
    and one whose plot did not draw (no canvas)."""
    text = demo_world.page.read_text()
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace('id="checkin-data">{"figures":[', 'id="checkin-data">{"figures":[0,', 1))
    opened = open_page(browser, broken, timeout_s=5)
    assert not opened.ready
    assert problems(opened.console)
    assert browser.find_element("id", "page-error").is_displayed()
    # a page whose data names no figure: its frames stay empty
    empty = tmp_path / "empty.html"
    empty.write_text(text.replace('id="checkin-data">{"figures":[', 'id="checkin-data">{"unused":[', 1)
                     .replace(',"distributions":', ',"figures":[],"distributions":', 1))
    opened = open_page(browser, empty, timeout_s=5)
    assert browser.find_elements("css selector", "figure.plot-frame canvas") == []
