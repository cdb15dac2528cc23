"""Fixtures for the robot tests: one model per session (loading the URDF is cheap but not free)."""
from __future__ import annotations

import pytest

from analysis.demo.robot import breve
from analysis.robot import RobotModel


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return breve()
