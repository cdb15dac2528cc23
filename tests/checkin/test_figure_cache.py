"""The Orchestrator's figure cache: an unchanged check-in copies its overlays instead of drawing.

Checked against the drawing itself: the first cached check-in draws (and stores), the second
must not call the drawing at all and must give the same bytes; a corrupted entry is drawn
again, and a different set of runs is a different entry.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from analysis.checkin import orchestrator
from analysis.checkin.orchestrator import run_checkin
from analysis.resources import DEMO_TEMPLATE


def _figure_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "figures").iterdir())}


def test_unchanged_checkin_copies_figures_and_a_bad_entry_is_redrawn(two_logs: Path, tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    cache = tmp_path / "cache"
    calls: list[int] = []
    draw = orchestrator.draw_overlays

    def counting(*a, **kw):
        calls.append(1)
        return draw(*a, **kw)

    monkeypatch.setattr(orchestrator, "draw_overlays", counting)
    first = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c1", cache_dir=cache, jobs=1, progress=False)
    assert len(calls) == 1
    drawn = _figure_bytes(first.checkin_dir)
    assert len(drawn) == sum(1 + (f.png is not None) + (f.data is not None) for f in first.manifest.figures) > 0
    assert sum(f.data is not None for f in first.manifest.figures) == len(first.manifest.figures) - sum(
        bool(f.zoom_of or f.headline) for f in first.manifest.figures)  # every overlay has its page data

    second = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c2", cache_dir=cache, jobs=1, progress=False)
    assert len(calls) == 1, "an unchanged check-in drew its figures again"
    assert second.cache_hits == 2
    assert _figure_bytes(second.checkin_dir) == drawn
    assert second.manifest.figures == first.manifest.figures
    for fig in second.manifest.figures:  # the manifest's hashes are those of the copied files
        for rel, want in ((fig.png, fig.sha256_png), (fig.pdf, fig.sha256_pdf), (fig.data, fig.sha256_data)):
            if rel is None:  # a figure only the report shows: no PNG, no page data
                assert want is None and (fig.zoom_of or fig.headline)
                continue
            assert hashlib.sha256((second.checkin_dir / rel).read_bytes()).hexdigest() == want

    (entry,) = (cache / "figures").iterdir()
    victim = next(entry.glob("*.png"))
    victim.write_bytes(victim.read_bytes()[:100])  # truncated: must not be copied
    third = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c3", cache_dir=cache, jobs=1, progress=False)
    assert len(calls) == 2
    assert _figure_bytes(third.checkin_dir) == drawn
    assert victim.read_bytes() == drawn[victim.name]  # the entry was healed

    (two_logs / "low_onset.mcap").unlink()  # other runs -> another entry, other figures
    fourth = run_checkin(DEMO_TEMPLATE, logs=two_logs, out=tmp_path / "c4", cache_dir=cache, jobs=1, progress=False)
    assert len(calls) == 3
    assert len(list((cache / "figures").iterdir())) == 2
    assert all(f.variants == ("incumbent",) for f in fourth.manifest.figures)
    assert json.loads((fourth.checkin_dir / "manifest.json").read_text())["figures"] == [
        f.to_dict() for f in fourth.manifest.figures]
