"""Redraw docs/history_trend.png: the history test's eleven simulated nights (the incumbent's
Gamma onset floor lowered 0.05 -> 0.020 on the seventh) through `checkin nightly`, then
`checkin history`. Run from the repository: `.venv/bin/python scripts/history_figure.py`."""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from analysis.cli import main  # noqa: E402
from analysis.demo.nights import simulate_nights  # noqa: E402
from analysis.resources import DEMO_TEMPLATE  # noqa: E402

NIGHTS = [f"2026-02-{d:02d}" for d in range(1, 12)]
PAGE = "# Onset floor\n\n<!-- evidence:begin id=floor metrics=pe_median variants=incumbent,low_onset -->\n<!-- evidence:end -->\n"

with tempfile.TemporaryDirectory() as tmp:
    base = Path(tmp)
    logs = simulate_nights(base / "in", NIGHTS, variants=["incumbent", "low_onset"], seeds=2, duration=6.0, rate=25.0,
                           changes={NIGHTS[6]: {"incumbent": {"controller.base.gamma_regularization.floor": 0.02}}})
    (base / "p" / "wiki" / "assets").mkdir(parents=True)
    (base / "p" / "wiki" / "floor.md").write_text(PAGE)
    # the demo template with the claims on the two variants flown (a claim naming no run is refused)
    data = yaml.safe_load(DEMO_TEMPLATE.read_text())
    data["claims"] = [c for c in data["claims"] if {c["candidate"], c.get("incumbent")} <= {"incumbent", "low_onset"}]
    template = base / "checkin.yaml"
    template.write_text(yaml.safe_dump(data, sort_keys=False))
    for night in NIGHTS:
        main(["nightly", str(template), "--logs", str(logs[night]), "--date", night, "--wiki", str(base / "p" / "wiki"), "--no-pdf",
              "--jobs", "1", "--project", str(base / "p")])
    assert main(["history", "--root", str(base / "p" / "logs"), "--experiment", "demo_inspection"]) == 0
    shutil.copyfile(base / "p" / "logs" / "history" / "demo_inspection" / "trends.png", REPO / "docs" / "history_trend.png")
print(f"wrote {REPO / 'docs' / 'history_trend.png'}")
