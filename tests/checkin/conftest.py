"""A short demo campaign simulated once per session for the Orchestrator tests.

The campaign's own 60 s pass at 25 Hz (the geometry of the default mission, sampled more
coarsely; see tests/demo/conftest.py), all nine variants.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from analysis.demo.campaign import DEFAULT_CAMPAIGN, simulate_campaign

SHORT_RATE = 25.0


@pytest.fixture(scope="session")
def demo_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo_campaign")
    simulate_campaign(DEFAULT_CAMPAIGN, out, rate=SHORT_RATE, jobs=2, progress=False)
    return out
