"""A short demo campaign simulated once per session for the Orchestrator tests.

The campaign's own 60 s pass at 25 Hz (the geometry of the default mission, sampled more
coarsely; see tests/demo/conftest.py), all nine variants, one seed each.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign

SHORT_RATE = 25.0


@pytest.fixture(scope="session")
def demo_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo_campaign")
    simulate_campaign(DEFAULT_CAMPAIGN, out, rate=SHORT_RATE, seeds=1, jobs=2, progress=False)
    return out


@pytest.fixture()
def two_logs(demo_logs: Path, tmp_path: Path) -> Path:
    """A copy of two variants' logs (the incumbent and the low onset) in a folder of their own."""
    sub = tmp_path / "logs"
    sub.mkdir()
    for v in ("incumbent", "low_onset"):
        shutil.copy(demo_logs / f"{v}.mcap", sub / f"{v}.mcap")
    return sub
