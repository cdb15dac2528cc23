"""Shared fixtures: where the real rosbag2 MCAP files live, temp folders for outputs."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

os.environ.setdefault("MPLBACKEND", "Agg")

# CI draws the same hypothesis examples on every run (a failure there is reproducible, not a
# coin toss); locally each run explores new ones.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

REPO = Path(__file__).resolve().parent.parent
#: Real MCAP files written by other projects (libmcap C++, the Go writer): ../shared/testdata
SHARED_TESTDATA = Path(os.environ.get("BREVE_SHARED_TESTDATA", REPO.parent / "shared" / "testdata"))
ROSBAG2 = SHARED_TESTDATA / "ros2-rosbag2"
#: Recordings made by other projects (evo, PlotJuggler, robot_localization, ...), see its README.md
REAL_RECORDINGS = SHARED_TESTDATA / "real-recordings"
#: why the tests that read them skip: how to place them (tests/data/real_recordings.toml names each one)
REAL_RECORDINGS_MISSING = (f"shared test data (real recordings of other projects) not found at {REAL_RECORDINGS}: "
                           "place them with python scripts/real_recordings.py place --mirror DIR")


@pytest.fixture(scope="session")
def rosbag2_dir() -> Path:
    if not ROSBAG2.is_dir():
        pytest.skip(f"shared test data not found at {ROSBAG2}")
    return ROSBAG2


@pytest.fixture(scope="session")
def real_recordings() -> Path:
    if not REAL_RECORDINGS.is_dir():
        pytest.skip(REAL_RECORDINGS_MISSING)
    return REAL_RECORDINGS


@pytest.fixture(scope="session")
def rosbag2_mcaps(rosbag2_dir: Path) -> list[Path]:
    return sorted(rosbag2_dir.rglob("*.mcap"))


@pytest.fixture(scope="session")
def pickplace_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The pick-and-place example's campaign (a fixed-base arm logged with standard ROS 2
    messages), simulated once per test session: every variant, three seeds."""
    from analysis.demo.pickplace import simulate_campaign

    out = tmp_path_factory.mktemp("pickplace") / "logs"
    simulate_campaign(REPO / "analysis_YAMLs" / "campaigns" / "pickplace.yaml", out, jobs=2)
    return out
