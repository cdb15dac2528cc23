"""Every figure of a real check-in and its report reads at print size: each text at least
8 pt at the width the report places it (read from the matplotlib objects), the figure as
wide as the report's text, and no dead space (what is drawn fills the figure)."""
from __future__ import annotations

import re
import shutil

import matplotlib

matplotlib.use("Agg")
import pytest
from matplotlib.text import Text

from analysis.checkin.orchestrator import run_checkin
from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign
from analysis.plots import overlay
from analysis.report import latex
from analysis.report.latex import write_report
from analysis.report.render import TEMPLATES_DIR
from analysis.resources import DEMO_TEMPLATE

MIN_PT = 8.0


def _text_width_in() -> float:
    """The report's text width, from its geometry (A4 paper less the two margins)."""
    tex = (TEMPLATES_DIR / "report.tex.j2").read_text()
    margin = re.search(r"\\usepackage\[margin=([\d.]+)cm\]\{geometry\}", tex)
    assert margin and "a4paper" in tex
    return (21.0 - 2 * float(margin.group(1))) / 2.54


def _placed_width(tex: str, stem: str) -> float:
    """The width the report includes a figure at, as a fraction of the text width."""
    m = re.search(r"\\includegraphics\[width=([\d.]*)\\linewidth[^\]]*\]\{" + re.escape(stem), tex)
    assert m, stem
    return float(m.group(1) or 1.0)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory: pytest.TempPathFactory):
    """Every figure a check-in (four demo variants) and its report draw, captured as
    matplotlib objects before they are saved: (file stem, figure), and the report's .tex."""
    tmp = tmp_path_factory.mktemp("print")
    simulate_campaign(DEFAULT_CAMPAIGN, tmp / "logs", rate=10.0, duration=30.0, seeds=1, progress=False,
                      variants=["incumbent", "low_onset", "incumbent_off", "low_onset_off"])
    captured = []
    real_save = overlay.save

    def capture(fig, out_dir, name, kinds=("png", "pdf")):
        captured.append((name, fig.get_size_inches().copy(), [
            (t.get_text(), t.get_fontsize()) for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()],
            fig.get_tightbbox(fig.canvas.get_renderer())))
        return real_save(fig, out_dir, name, kinds)

    mp = pytest.MonkeyPatch()
    mp.setattr(overlay, "save", capture)
    mp.setattr(latex, "save", capture)
    try:
        folder = run_checkin(DEMO_TEMPLATE, logs=tmp / "logs", out=tmp / "run" / "checkin_PM0130", cache_dir=False,
                             progress=False, jobs=1).checkin_dir
        res = write_report(folder, pdf=False)
    finally:
        mp.undo()
    return captured, res.tex_path.read_text()


def test_every_figure_reads_at_print_size(drawn) -> None:
    captured, tex = drawn
    names = {name for name, *_ in captured}
    assert {"s_min_J", "s_min_J-zoom", "s_min_J-page1", "ee_position_error"} <= names
    assert any(n.startswith("dist") for n in names)  # the claims' distribution figures
    text_in = _text_width_in()
    checked = 0
    for name, size, texts, _ in captured:
        placed = next((f for f in re.findall(r"\{(fig\d\d-[A-Za-z0-9-]+|dist\d\d-[A-Za-z0-9-]+)\.pdf\}", tex)
                       if f.split("-", 1)[1] == name.replace("_", "-") or f == name), None)
        # a figure the report does not include (a zoom no claim shows) is for the wiki: as if placed
        scale = (_placed_width(tex, placed) if placed else 1.0) * text_in / size[0]
        assert scale == pytest.approx(1.0, abs=0.01), (name, scale)  # drawn at the size it is printed
        for text, pt in texts:
            assert pt * scale >= MIN_PT, (name, text, pt * scale)
            checked += 1
    assert checked > 100


def test_no_dead_space(drawn) -> None:
    captured, _ = drawn
    for name, size, _, bbox in captured:
        # what is drawn spans the figure: no empty margin beside a legend, none below it
        assert bbox.width >= 0.93 * size[0], (name, bbox.width, size[0])
        assert bbox.height >= 0.9 * size[1], (name, bbox.height, size[1])
        assert bbox.x1 <= size[0] + 0.02 and bbox.y0 >= -0.02, (name, bbox)


@pytest.mark.skipif(shutil.which("latexmk") is None, reason="no TeX")
def test_figures_fill_the_text_width_in_the_pdf(drawn) -> None:
    _, tex = drawn
    widths = re.findall(r"\\includegraphics\[width=([^\]]*)\]", tex)
    assert widths and set(widths) == {"\\linewidth"}
