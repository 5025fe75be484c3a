"""Fixtures for the online-session tests."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.online.robot import robot_scene
from harvestplan.scene.generators import uniform_scene, with_retries


@pytest.fixture()
def live_scene(paper):
    """A 30-fruit dynamic scene with late detections and 1 cm position noise."""
    base = with_retries(uniform_scene(paper, 30, np.random.default_rng(3)), np.random.default_rng(4), 0.3)
    return robot_scene(base, 3, late_fraction=0.3, late_horizon_s=80.0, noise_m=0.01)
