"""The history on a night's page: the trend as of that night, never a later one.

Three nights appended to a history as the nightly appends them; then the pages of all three
are (re)written, as ``checkin report --html`` does on an old check-in folder: each embeds the
trend figure of the nights up to and including its own, and says which night that is.
"""
from __future__ import annotations

import base64
import json
import re
import shutil
from pathlib import Path

from analysis import cli
from analysis.cli import outputs
from analysis.contract.layout import history_figures_dir
from analysis.history.night import append
from tests.history.history_synth import write_checkin

NIGHTS = ["2026-12-01", "2026-12-02", "2026-12-03"]


def _embedded_trend(page: Path) -> tuple[bytes, str]:
    text = page.read_text(encoding="utf-8")
    m = re.search(r'<figure class="trend"><img alt="[^"]*" src="data:image/png;base64,([^"]+)"><figcaption>(.*?)</figcaption>',
                  text, re.S)
    assert m is not None, "no trend figure on the page"
    return base64.b64decode(m.group(1)), m.group(2)


def test_a_nights_page_shows_the_trend_up_to_that_night(tmp_path: Path) -> None:
    root = tmp_path / "out"
    folders = []
    for i, night in enumerate(NIGHTS):  # pe rises on the last night: the latest trend differs from the earlier ones
        runs = {"base": [{"pe": 1.0 + 0.01 * s + (5.0 if i == 2 else 0.0)} for s in range(3)],
                "cand": [{"pe": 2.0 + 0.01 * s} for s in range(3)]}
        folders.append(write_checkin(root, night, runs))
        append(folders[-1], figures=True)
    latest = (history_figures_dir(root, "exp") / "trends.png").read_bytes()
    for k, folder in enumerate(folders):
        page = outputs.page(folder)  # what `checkin report --html` and `checkin adjudicate` call
        png, caption = _embedded_trend(page)
        assert (png == latest) == (k == len(NIGHTS) - 1)  # the last night's is the experiment's latest (copied)
        side = json.loads((folder / "trend" / "trends.json").read_text())
        assert [x["night"] for x in side["inputs"]] == NIGHTS[: k + 1]
        assert side["inputs"][-1]["manifest"] == f"{folder.relative_to(root).as_posix()}/manifest.json"
        assert png == (folder / "trend" / "trends.png").read_bytes()
        assert f"up to and including this night, {NIGHTS[k]}" in caption and "not this night" not in caption


def test_report_html_of_an_old_checkin_folder_draws_its_nights_trend(tmp_path: Path, capsys) -> None:
    root = tmp_path / "out"
    folders = [write_checkin(root, night, {"base": [{"pe": 1.0 + i}], "cand": [{"pe": 2.0}]}) for i, night in enumerate(NIGHTS)]
    for folder in folders:
        append(folder, figures=True)
    old = folders[0]
    assert not (old / "trend").exists()   # a check-in folder written before the page had its own trend
    code = cli.main(["report", str(old), "--no-pdf", "--html"])
    assert code == 0, capsys.readouterr()
    png, caption = _embedded_trend(old / "index.html")
    assert png != (history_figures_dir(root, "exp") / "trends.png").read_bytes()
    assert png == (old / "trend" / "trends.png").read_bytes()
    assert f"this night, {NIGHTS[0]}" in caption


def test_a_checkin_folder_copied_out_alone_starts_no_history_there(tmp_path: Path, capsys) -> None:
    """The page of a check-in copied without its output root's history: no trend figure, and the
    page says why; nothing is started there (it drew a new history of one night and showed it as
    the experiment's nights up to this one)."""
    root = tmp_path / "out"
    folders = [write_checkin(root, night, {"base": [{"pe": 1.0 + i}], "cand": [{"pe": 2.0}]}) for i, night in enumerate(NIGHTS)]
    for folder in folders:
        append(folder, figures=True)
    elsewhere = tmp_path / "copy"
    copied = elsewhere / folders[1].relative_to(root)
    shutil.copytree(folders[1], copied)
    shutil.rmtree(copied / "trend", ignore_errors=True)
    code = cli.main(["report", str(copied), "--no-pdf", "--html"])
    assert code == 0, capsys.readouterr()
    assert not (elsewhere / "history.duckdb").exists()
    assert not (copied / "trend").exists()
    text = (copied / "index.html").read_text(encoding="utf-8")
    assert '<figure class="trend">' not in text
    assert re.search(r'<p class="missing">No trend figure as of this night: [^<]*history\.duckdb: no history database here',
                     text), text[text.find("No trend"):][:300]
