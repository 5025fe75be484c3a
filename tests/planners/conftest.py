"""Fixtures for the planner tests."""

from __future__ import annotations

import pytest

from harvestplan.robot.description import Robot
from harvestplan.robot.io import paper_robot


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The paper's 4-arm robot."""
    return paper_robot()
