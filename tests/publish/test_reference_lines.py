"""Reference lines (floors, levels, gates' bounds) are never taken for a variant, in the PDF's
figures and on the page alike: no variant is drawn in their colours (no grey variant), each is
thinner than every variant's line and dotted or dash-dotted where variants are solid or dashed,
and drawn beneath the variants' lines, so a targeting-off variant lying on the 0.025 floor keeps
its colour and dashes; the page draws each line from the same style as the PDF."""
from __future__ import annotations

import colorsys
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest
from matplotlib.colors import to_hex, to_rgb
from pagekit import DemoWorld, open_page, page_data, problems

from analysis.contract.folder import load_checkin
from analysis.plots import reference
from analysis.plots.envelope import envelope
from analysis.plots.overlay import FIGURE_KINDS, FigureRequest, Series, assign_styles, pyplot

#: nine variants as the demo names them, the two flown in the other regime dashed
VARIANTS = ["incumbent", "floor_0p010", "floor_0p030", "floor_0p035", "floor_0p070", "incumbent_off", "low_onset",
            "low_onset_damping_1em3", "low_onset_off"]
OFF = {"incumbent_off", "low_onset_off"}
ALL_REFERENCE = (*reference.FLOORS, *reference.GATES, reference.LEVEL)


def _saturation(colour: str) -> float:
    return colorsys.rgb_to_hls(*to_rgb(colour))[2]


def test_no_reference_line_can_be_taken_for_a_variant() -> None:
    styles = assign_styles(VARIANTS, "incumbent", OFF)
    for name, st in styles.items():
        if name != "incumbent":  # black is the incumbent's, drawn wider than any reference line
            assert _saturation(st.colour) > 0.3, (name, st.colour)  # no grey variant: grey is the floors'
    colours = {st.colour.lower() for st in styles.values()}
    for ref in ALL_REFERENCE:
        assert ref.colour.lower() not in colours
        assert ref.width < min(s.linewidth for s in styles.values())
        assert ref.dash and reference.DOT in ref.dash  # dotted or dash-dotted: never solid, never plain dashes
    floors = {ref.dash for ref in reference.FLOORS}
    assert len(floors) == len(reference.FLOORS)  # the floors of one figure each their own pattern


def test_a_variant_lying_on_a_floor_is_drawn_over_it_and_the_floor_over_the_bands() -> None:
    t = np.linspace(0.0, 60.0, 600)
    level = {v: 0.025 if v in OFF else 0.05 + 0.002 * i for i, v in enumerate(VARIANTS)}  # the OFF ones on the floor
    series = tuple(Series(v, f"{v}_s{k}", envelope(t, level[v] * (1 + 0.01 * k + 0.02 * np.sin(t))))
                   for v in VARIANTS for k in range(3))
    req = FigureRequest(name="s_min_J", kind="overlay", title="s_min_J", ylabel="s_min_J [-]", yscale="log",
                        series=series, shade=((12.0, 48.0),), shade_label="operational window",
                        hlines=((0.025, "safety floor 0.025"), (0.05, "onset floor 0.05")))
    styles = assign_styles(VARIANTS, "incumbent", OFF)
    fig = FIGURE_KINDS["overlay"](req, styles)
    ax = fig.axes[0]
    floors = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]  # axhline: x from 0 to 1 in axes units
    variants = [ln for ln in ax.get_lines() if ln not in floors]
    assert len(floors) == 2 and len(variants) == len(VARIANTS)
    for k, ln in enumerate(floors):
        ref = reference.floor(k)
        assert to_hex(ln.get_color()) == ref.colour and ln.get_linewidth() == ref.width
        assert ln.zorder < min(v.zorder for v in variants)
        assert ln.zorder > max(c.zorder for c in ax.collections)  # the bands of the runs
    pyplot().close(fig)


def test_the_page_carries_the_pdfs_reference_styles(demo_world: DemoWorld) -> None:
    data = page_data(demo_world.page)
    checkin = load_checkin(demo_world.checkin)
    template_lines = 0
    for fig in data["figures"]:
        floors = [ln for ln in fig["lines"] if ln["kind"] == "floor"]
        gates = [ln for ln in fig["lines"] if ln["kind"] == "gate"]
        template_lines += len(floors)
        for k, ln in enumerate(floors):
            assert {x: ln[x] for x in ("colour", "dash", "width")} == reference.floor(k).to_dict()
        for k, ln in enumerate(gates):
            assert {x: ln[x] for x in ("colour", "dash", "width")} == reference.gate(k).to_dict()
        variants = {b["colour"].lower() for b in fig["bands"]}
        assert not variants & {ln["colour"].lower() for ln in fig["lines"]}
    assert template_lines >= 2 and checkin.figures  # the demo's floors (s_min_J, s_min_G)
    marks = [m for d in data["distributions"] for p in d["panels"] for m in p["marks"] if m["kind"] != "point"]
    assert marks and all(m["dash"] and m["width"] < 1.2 for m in marks)
    assert {m["colour"] for m in marks if m["label"].startswith("gate ")} == {reference.GATE_COLOUR}


@pytest.mark.usefixtures("demo_world")
def test_the_pages_legend_shows_each_reference_line_as_drawn(browser: Any, demo_world: DemoWorld) -> None:
    opened = open_page(browser, demo_world.page)
    assert opened.ready and problems(opened.console) == []
    swatch = browser.execute_script("""
        const li = [...document.querySelectorAll('#figure-s_min_J .legend li.ref')]
            .find(l => l.textContent.indexOf('safety floor') >= 0);
        const ln = li.querySelector('svg line');
        return {stroke: ln.getAttribute('stroke'), dash: ln.getAttribute('stroke-dasharray')};""")
    floor = reference.floor(0)
    assert swatch == {"stroke": floor.colour, "dash": " ".join(f"{d:g}" for d in floor.dash)}
