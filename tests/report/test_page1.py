"""Page 1 decides on one page: the title block, every claim's verdict with its deciding reason,
the headline table (9 variants x 8 summary metrics, each value with its spread, each change with
its interval, the k/n mark of a value some runs were left out of) and the headline figure, at 1,
5 and 20 seeds, on a night after another with the demo's three kinds of claim; every text 8 pt
or larger; nothing past the margin. Past that (twice the variants, four claims and a step on the
night) the figure stays at the foot of page 1, the table goes on over page 2 under its header
and the claims follow it there: no page is left half empty.

Read from the compiled PDF (pdftotext's words and their boxes) and the .aux (the page of the
headline figure's label)."""
from __future__ import annotations

import copy
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from analysis.contract.history import Change, HistoryNote, MetricDelta, Step, history_document
from analysis.contract.records import FigureRecord
from analysis.plots.envelope import envelope
from analysis.plots.overlay import FigureRequest, Series, assign_styles, render
from analysis.provenance import sha256_file
from analysis.report.latex import write_report

from .conftest import BASE_VARIANTS, CLAIMS_YAML, UNITS, MakeCheckin

HAVE_TEX = shutil.which("pdflatex") is not None and shutil.which("pdftotext") is not None
pytestmark = [pytest.mark.tex, pytest.mark.skipif(not HAVE_TEX, reason="pdflatex/pdftotext not installed")]
#: A4 in PostScript points and the report's 2 cm margins
PAGE_W, MARGIN = 595.28, 2 / 2.54 * 72
#: the height pdftotext gives a word of 8 pt Computer Modern (cmr8 7.1, cmtt8 6.6; 7 pt: 6.2 and 5.8)
MIN_WORD_H = 6.4


#: the demo's other variants (their names as long as the demo's: ``low_onset_damping_1em3`` is 22
#: characters); past them, more of their kind
EXTRA_NAMES = ("floor_0p030", "floor_0p070", "low_onset_damping_1em3")


def _variants(count: int, seeds: int) -> dict:
    """``count`` variants, the claims' six first, two of them in the other regime, each flown on
    ``seeds`` seeds (common random numbers: the same offsets for every variant)."""
    base = list(BASE_VARIANTS.items())
    out: dict = {}
    offsets = [float(o) for o in np.linspace(-0.012, 0.012, seeds)] if seeds > 1 else [0.0]
    for i in range(count):
        name, spec = base[i % len(base)]
        spec = copy.deepcopy(spec)
        first = spec["seeds"][0]
        if i >= len(base):
            k = i - len(base)
            name = EXTRA_NAMES[k] if k < len(EXTRA_NAMES) else f"floor_0p1{k:02d}"
            first = {key: v * (1.02 + i / 100) for key, v in first.items()}
        spec["seeds"] = [{key: v * (1 + o * (1 + 0.1 * (j % 3))) if key.startswith("pe") else v * (1 + o / 4)
                          for j, (key, v) in enumerate(first.items())} for o in offsets]
        out[name] = spec
    return out


def _headline_figure(folder: Path, variants: dict) -> None:
    """The demo's first-page figure, drawn by the tool from each run's trace: added to the
    manifest as the headline figure."""
    t = np.linspace(0.0, 60.0, 1200)
    series = tuple(Series(v, f"{v}_s{k}", envelope(t, 0.03 * np.exp(-t / (10 + 3 * i)) * (1 + 0.01 * k) + 1e-6))
                   for i, v in enumerate(variants) for k in range(len(variants[v]["seeds"])))
    off = {v for v, s in variants.items() if s["targeting"] == "off"}
    req = FigureRequest(name="s_min_J-page1", kind="overlay", title="", ylabel="s_min(J_oplus) [-]", yscale="log",
                        series=series, shade=((12.0, 48.0),), shade_label="operational window",
                        hlines=((0.025, "safety floor 0.025"),), compact=True)
    _, pdf = render(req, assign_styles(list(variants), "incumbent", off), folder / "figures", png=False)
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["summary_metrics"] = list(UNITS)  # the 8 summary metrics
    manifest["figures"].append(FigureRecord(
        name="s_min_J-page1", png=None, pdf="figures/s_min_J-page1.pdf", title="Singularity witness", signal="s_min_J",
        sha256_png=None, sha256_pdf=sha256_file(pdf), variants=tuple(variants), headline=True,
        description="Distance to the end-effector singularity: the smallest singular value of the undamped J_oplus "
                    "against the 0.025 safety floor. A variant that dives below the floor in the operational window "
                    "flies into the reach singularity.").to_dict())
    (folder / "manifest.json").write_text(json.dumps(manifest))


def _history(folder: Path, variants: dict, step: bool) -> None:
    """A night after another: what changed, every headline metric against last night and, with
    ``step``, a step of one variant's metric."""
    stepped = Step(variant="gentle", metric="pe_p99", unit="m", night="2026-12-14", checkin_id="checkin_PM0130",
                previous_night="2026-12-13", before=0.171, after=0.150, nights_before=6, nights_after=1, noise=0.002,
                z=7.5, kind="improvement", better="lower",
                changes=(Change("parameter", "controller.ee.gain", 1.0, 1.2),))
    deltas = tuple(MetricDelta(m, UNITS[m], v, 0.1, 0.1) for m in UNITS for v in variants)
    note = HistoryNote(experiment="demo", checkin_id="checkin_PM0130", night="2026-12-14", nights=7,
                       previous_checkin_id="checkin_PM0129", previous_night="2026-12-13", steps=(stepped,) if step else (),
                       recent_steps=(), since_last_night=deltas,
                       changes=(Change("tool commit", "", "c16f85cb5abc", "3b16d1d8b3a6"),),
                       variant_changes={"gentle": (Change("parameter", "controller.ee.gain", 1.0, 1.2),)},
                       rule="the rule", database="/x/history.duckdb", inputs=(), tool_version="0.1.0", git_commit="abc",
                       time="2026-12-14T13:40:00+00:00")
    (folder / "history.json").write_bytes(history_document(note))


def _damage_one_run(variant: str):
    def edit(runs: list[dict], metrics: list[dict]) -> None:
        run = next(r for r in runs if r["variant"] == variant)
        run["status"], run["reasons"] = "damaged", ["the log ends 12 s early"]
    return edit


def _compile(tex: Path) -> tuple[str, Path, str]:
    work = tex.parent
    for _ in range(3):  # longtable settles its columns, the .aux the page the table ends on
        subprocess.run(["pdflatex", "-interaction=nonstopmode", "-no-shell-escape", tex.name], cwd=work,
                       capture_output=True, check=False, timeout=180)
    return (work / "report.log").read_text(errors="replace"), work / "report.pdf", (work / "report.aux").read_text()


def _words(pdf: Path, page: int) -> list[tuple[str, float, float, float, float]]:
    """(word, xMin, yMin, xMax, yMax) of every word on ``page``."""
    html = subprocess.run(["pdftotext", "-bbox", "-f", str(page), "-l", str(page), str(pdf), "-"],
                          capture_output=True, text=True, check=True).stdout
    return [(m.group(5), *map(float, m.group(1, 2, 3, 4))) for m in
            re.finditer(r'<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">([^<]*)</word>', html)]


def _text(pdf: Path, page: int) -> str:
    """The page's text with every space and line break taken out (a name broken after an
    underscore reads whole)."""
    out = subprocess.run(["pdftotext", "-f", str(page), "-l", str(page), str(pdf), "-"], capture_output=True,
                         text=True, check=True).stdout
    return "".join(out.split())


#: the demo's three claims' kinds: a REJECT, an ACCEPT or INCONCLUSIVE, a regime proxy
DEMO_CLAIMS = yaml.safe_dump({"claims": [c for c in yaml.safe_load(CLAIMS_YAML)["claims"] if c["id"] != "damping_helps"]},
                             sort_keys=False)


def _report(make_checkin: MakeCheckin, count: int, seeds: int, *, claims: str = DEMO_CLAIMS,
            step: bool = False) -> tuple[str, Path, str, dict]:
    """The report of ``count`` variants on ``seeds`` seeds (one run of ``low_onset`` damaged
    from 5 seeds on) on a night after another: (the log, the PDF, the .aux, the variants)."""
    variants = _variants(count, seeds)
    folder = make_checkin(variants=variants, claims=claims, edit=_damage_one_run("low_onset") if seeds >= 5 else None)
    _headline_figure(folder, variants)
    _history(folder, variants, step)
    return (*_compile(write_report(folder, pdf=False).tex_path), variants)


def _page1_log(log: str) -> str:
    """What the log says before page 1 was shipped out (``[1``)."""
    return re.split(r"\[1[\s{\]]", log, maxsplit=1)[0]


def _table_tops(words: list[tuple[str, float, float, float, float]]) -> list[float]:
    """The top of each header of the headline table on a page: its first column's ``variant``
    below the heading ``Headline numbers`` (on a page without it, the table's continuation:
    every such header; the history's table of steps has one too, above the heading)."""
    heading = min([y0 for w, x0, y0, *_ in words if w == "Headline" and x0 < MARGIN + 2] + [1e9])
    heading = 0.0 if heading == 1e9 else heading
    return [y0 for w, x0, y0, *_ in words if w in ("variant", "variant,") and x0 < MARGIN + 2 and y0 > heading]


def _header_metrics(words: list[tuple[str, float, float, float, float]]) -> list[list[str]]:
    """The metric names in each header of the headline table on a page: its words right of the
    variant column grouped by their right ends (the columns are right aligned, 48 pt or more
    apart; a unit or arrow ends a few points short), a column's lines (a name broken after an
    underscore) read top to bottom, the unit and the arrow taken off."""
    headers = []
    for top in _table_tops(words):
        cells = sorted((x1, y0, x0, w) for w, x0, y0, x1, _ in words if top - 1 <= y0 <= top + 30 and x0 > MARGIN + 60)
        columns: list[list[tuple[float, float, str]]] = []
        for i, (x1, y0, x0, w) in enumerate(cells):
            if i == 0 or x1 - cells[i - 1][0] > 20:
                columns.append([])
            columns[-1].append((y0, x0, w))
        names = ["".join(w for *_, w in sorted(parts)) for parts in columns]
        headers.append([re.sub(r"\[[^]]*\]|[↓↑]", "", n) for n in names])
    return headers


def _row_names(words: list[tuple[str, float, float, float, float]]) -> list[str]:
    """The variants named in the headline table's first column on a page, top to bottom (a
    name broken after an underscore read whole; the regime and mark lines below it left out),
    up to the first gap taller than a row (the figure's axes below the table)."""
    left = MARGIN + 0.14 * (PAGE_W - 2 * MARGIN)
    tops = _table_tops(words)
    lines: dict[float, str] = {}
    for w, x0, y0, x1, _ in words:
        if tops and y0 > tops[0] + 30 and x0 < MARGIN + 2 and x1 < left and w != "†":
            lines[y0] = lines.get(y0, "") + w
    names, part, last = [], "", None
    for y, text in sorted(lines.items()):
        if text.startswith(("k/n", "Left")) or (last is not None and y - last > 40):
            break
        last = y
        if text.startswith(("targeting=", "(")):
            continue
        part += text
        if not part.endswith("_"):
            names.append(part)
            part = ""
    return names


@pytest.mark.parametrize("seeds", [1, 5, 20])
def test_page1_holds_the_verdicts_the_table_and_the_figure(make_checkin: MakeCheckin, seeds: int) -> None:
    log, pdf, aux, variants = _report(make_checkin, 9, seeds)
    page1, words = _text(pdf, 1), _words(pdf, 1)
    for claim in ("low_onset_beats_incumbent", "gentle_gain", "low_onset_off_proxy"):
        assert claim in page1
    assert all(v in page1 for v in ("REJECT", "INCONCLUSIVE"))
    assert "Sincelastnight" in page1
    # one header, every summary metric in it, every variant's row below it on page 1
    assert _header_metrics(words) == [list(UNITS)]
    table = page1.split("Headlinenumbers")[1].split("Figure1:")[0]
    assert _row_names(words) == list(variants)
    # the figure and its caption on page 1 (the label's page in the .aux), the figure's own words too
    assert re.search(r"\\newlabel\{fig:headline\}\{\{1\}\{1\}", aux), re.findall(r"\\newlabel\{fig:headline\}.*", aux)
    assert "Figure1:Distancetotheend-effectorsingularity" in page1 and "safetyfloor0.025" in page1
    # page 2 starts with the claims: nothing of page 1 was pushed onto it
    assert _text(pdf, 2).startswith("1Claims")
    # the spread, the change's interval and the mark of the value a damaged run was left out of
    if seeds > 1:
        assert f"{seeds}runseach" in table and "±" in table and re.search(r"[−+]\d+\.\d±\d+\.\d%", table)
        assert f"targeting=on({seeds - 1}/{seeds})" in table
        assert "Leftoutofthesevalues:runlow_onset_s0(low_onset):damaged" in table
    assert "Overfull \\hbox" not in _page1_log(log), re.findall(r"Overfull \\hbox.*", _page1_log(log))
    assert max(x1 for _, _, _, x1, _ in words) <= PAGE_W - MARGIN + 0.5


@pytest.mark.parametrize("seeds", [1, 20])
def test_every_text_on_page1_is_8_pt_or_larger(make_checkin: MakeCheckin, seeds: int) -> None:
    _, pdf, _, _ = _report(make_checkin, 9, seeds)
    tex = (pdf.parent / "report.tex").read_text().split("\\section{Claims}")[0]
    assert "\\scriptsize" not in tex and "\\tiny" not in tex
    words = _words(pdf, 1)
    caption = next(y0 for w, _, y0, _, _ in words if w == "Figure")
    figure_top = caption - 200  # the figure's own text is checked at print size by test_figure_print
    small = []
    for i, (w, x0, y0, _, y1) in enumerate(words):
        # an exponent (10^-2) and the incumbent's dagger are set smaller by TeX, as marks of the number
        exponent = re.fullmatch(r"[−-]?\d{1,3}", w) and any(
            b.endswith("10") and abs(bx1 - x0) < 1.5 and by0 < y1 and y0 < by1 for b, _, by0, bx1, by1 in words)
        if y0 < figure_top and y1 - y0 < MIN_WORD_H and not exponent and w != "†":
            small.append((w, words[i - 1][0], round(y1 - y0, 2)))
    assert small == []


def test_past_one_page_the_figure_stays_and_the_claims_follow_the_table(make_checkin: MakeCheckin) -> None:
    """Eighteen variants at five seeds, four claims and a step on the night: more than page 1
    holds. The figure stays at its foot, the table's rows go on over page 2 under its repeated
    header, and the claims start after them on page 2 (a \\clearpage there would leave page 2
    holding a few rows)."""
    log, pdf, aux, variants = _report(make_checkin, 18, 5, claims=CLAIMS_YAML, step=True)
    assert re.search(r"\\newlabel\{fig:headline\}\{\{1\}\{1\}", aux)
    assert "\\gdef\\brevetableend{2}" in aux
    page1, page2 = _text(pdf, 1), _text(pdf, 2)
    names = list(variants)
    assert "Figure1:Distancetotheend-effectorsingularity" in page1 and "1Claims" not in page1
    on1, on2 = _row_names(_words(pdf, 1)), _row_names(_words(pdf, 2))
    assert on1 + on2 == names and on1  # the table starts on page 1, above the figure
    assert _header_metrics(_words(pdf, 2)) == [list(UNITS)]  # the header repeated
    assert "1Claims" in page2 and page2.index("1Claims") > page2.index(names[-1])
    # the claims fill the rest of page 2: its words reach the foot of the text block
    assert max(y1 for *_, y1 in _words(pdf, 2)) > 841.89 - MARGIN - 60
    assert "Overfull \\hbox" not in _page1_log(log), re.findall(r"Overfull \\hbox.*", _page1_log(log))
