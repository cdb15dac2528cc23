"""The pick-and-place campaign, simulated once per test session (all variants, three seeds)."""
from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def campaign_logs(pickplace_logs: Path) -> dict[str, Path]:
    """The session's one simulation of the campaign (tests/conftest.py), by run name."""
    return {p.stem: p for p in sorted(pickplace_logs.glob("*.mcap"))}
