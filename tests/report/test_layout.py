"""The report's layout, checked on the compiled pages (pdflatex's log and pdftotext's word boxes):
nothing runs past the margin (the headline table at 8 summary metrics and 9 variants, the input
logs' sha256), every value of a headline column is flush right (the incumbent's too), a zoom
shown for several claims names them all, reference lines are never a variant's colour, and a
distribution figure's title is never cut."""
from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from analysis.contract.folder import load_checkin
from analysis.plots.envelope import Envelope
from analysis.plots.overlay import FIGURE_KINDS, OKABE_ITO, FigureRequest, Series, assign_styles, pyplot
from analysis.report.claims import evaluate
from analysis.report.latex import Placed, build_context, write_report

from .conftest import BASE_VARIANTS, UNITS

HAVE_TEX = shutil.which("pdflatex") is not None and shutil.which("pdftotext") is not None
#: A4 in PostScript points and the report's 2 cm margins
PAGE_W, MARGIN = 595.28, 2 / 2.54 * 72


def _nine_variants() -> dict:
    variants = copy.deepcopy(BASE_VARIANTS)
    for i in range(3):
        extra = copy.deepcopy(variants["gentle"])
        extra["seeds"][0] = {k: v * (1.01 + i / 100) for k, v in extra["seeds"][0].items()}
        variants[f"gentle_copy_{i}"] = extra
    return variants


def _compile(tex: Path) -> tuple[str, Path]:
    work = tex.parent
    for _ in range(2):  # longtable settles its columns on the second pass
        subprocess.run(["pdflatex", "-interaction=nonstopmode", "-no-shell-escape", tex.name], cwd=work,
                       capture_output=True, check=False, timeout=180)
    return (work / "report.log").read_text(errors="replace"), work / "report.pdf"


def _words(pdf: Path, page: int) -> list[tuple[str, float, float]]:
    """(word, xMin, xMax) of every word on ``page`` (pdftotext -bbox)."""
    html = subprocess.run(["pdftotext", "-bbox", "-f", str(page), "-l", str(page), str(pdf), "-"],
                          capture_output=True, text=True, check=True).stdout
    return [(m.group(3), float(m.group(1)), float(m.group(2))) for m in
            re.finditer(r'<word xMin="([\d.]+)" yMin="[\d.]+" xMax="([\d.]+)" yMax="[\d.]+">([^<]*)</word>', html)]


@pytest.mark.tex
@pytest.mark.skipif(not HAVE_TEX, reason="pdflatex/pdftotext not installed")
def test_nothing_runs_past_the_margin_and_headline_values_align(make_checkin, tmp_path: Path) -> None:
    folder = make_checkin(variants=_nine_variants())
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["summary_metrics"] = list(UNITS)  # 8 columns
    (folder / "manifest.json").write_text(json.dumps(manifest))
    res = write_report(folder, pdf=False)
    log, pdf = _compile(res.tex_path)
    assert "Overfull \\hbox" not in log, re.findall(r"Overfull \\hbox.*", log)
    page1 = _words(pdf, 1)
    right = PAGE_W - MARGIN
    assert max(x1 for _, _, x1 in page1) <= right + 0.5
    # pe_p99: the incumbent's 0.178 and low_onset's 0.107 end where the column ends (one alignment for all rows)
    ends = {w: x1 for w, _, x1 in page1 if w in ("0.178", "0.107", "0.150")}
    assert len(ends) == 3 and max(ends.values()) - min(ends.values()) < 0.3, ends
    # the input logs' sha256 inside the margin, whole
    checkin = load_checkin(folder)
    pages = int(re.search(r"Pages:\s+(\d+)", subprocess.run(["pdfinfo", str(pdf)], capture_output=True,
                                                            text=True).stdout).group(1))
    hashes = {r.sha256 for r in checkin.runs}
    seen = {}
    for page in range(1, pages + 1):
        for w, _, x1 in _words(pdf, page):
            if w in hashes:
                seen[w] = x1
    assert set(seen) == hashes
    assert max(seen.values()) <= right + 0.5


def test_a_zoom_shown_for_several_claims_names_them_all(checkin_dir: Path) -> None:
    checkin = load_checkin(checkin_dir)
    verdicts = evaluate(checkin)
    claims = [v.claim_id for v in verdicts][:3]
    placed = Placed([("s_min_J_overlay", "fig01.pdf")], {}, {c: ["s_min_J_overlay"] for c in claims})
    context = build_context(checkin, verdicts, False, placed)
    first, *later = [c for c in context["claims"] if c["claim_id"] in claims]
    assert [z["claims"] for z in first["zooms"]] == [claims]  # drawn once, naming every claim it is shown for
    assert all(c["zooms"] == [] and c["zoom_refs"] for c in later)


def test_reference_lines_are_never_a_variants_colour() -> None:
    t = np.arange(10.0)
    env = Envelope(t, t, t, t)
    variants = ["incumbent", *(f"v{i}" for i in range(9))]
    styles = assign_styles(variants, "incumbent")
    req = FigureRequest(name="f", kind="overlay", title="t", ylabel="y", yscale="linear",
                        series=tuple(Series(v, v, env) for v in variants),
                        hlines=((1.0, "limit 25 N m"), (2.0, "floor"), (3.0, "third"), (4.0, "fourth")))
    fig = FIGURE_KINDS["overlay"](req, styles)
    from matplotlib.colors import to_hex

    ax = fig.axes[0]
    hline_colours = {to_hex(line.get_color()) for line in ax.lines if len(set(line.get_ydata())) == 1
                     and line.get_ydata()[0] in (1.0, 2.0, 3.0, 4.0)}
    variant_colours = {st.colour.lower() for st in styles.values()}
    assert hline_colours and not hline_colours & {c.lower() for c in OKABE_ITO} and not hline_colours & variant_colours
    patterns = {str(line._unscaled_dash_pattern) for line in ax.lines if to_hex(line.get_color()) in hline_colours}
    assert len(patterns) == 4  # told apart by their dashes
    pyplot().close(fig)


def test_a_distribution_title_is_never_cut(make_checkin, tmp_path: Path) -> None:
    from analysis.plots.distribution import draw
    from analysis.views.distributions import distribution_figure

    claims = (Path(__file__).parent / "conftest.py").read_text().split('CLAIMS_YAML = """\\\n')[1].split('"""')[0]
    long_id = "low_onset_damping_beats_incumbent_on_every_night_of_the_week"
    folder = make_checkin(claims=claims.replace("id: low_onset_beats_incumbent", f"id: {long_id}", 1))
    checkin = load_checkin(folder)
    verdict = next(v for v in evaluate(checkin) if v.claim_id == long_id)
    spec = distribution_figure(checkin, verdict, {})
    assert spec is not None and spec.title.endswith("distributions of the claimed metrics' signals")
    fig = draw(spec)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (title,) = [t for t in fig.texts if "distributions" in t.get_text() or "signals" in t.get_text()]
    box = title.get_window_extent(renderer)
    assert box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1  # inside the figure: nothing clipped
    assert title.get_text().replace("\n", " ").endswith("distributions of the claimed metrics' signals")
    pyplot().close(fig)
