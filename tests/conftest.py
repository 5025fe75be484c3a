"""Shared fixtures: the paper robot and small seeded scenes."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from harvestplan.robot.io import load_robot  # noqa: E402
from harvestplan.scene.generators import uniform_scene, with_retries  # noqa: E402


@pytest.fixture(scope="session")
def paper():
    """The paper's 4-arm robot."""
    return load_robot("paper")


@pytest.fixture()
def scene25(paper):
    """A seeded static 25-fruit uniform scene."""
    return uniform_scene(paper, 25, np.random.default_rng(7))


@pytest.fixture()
def dyn_scene25(paper):
    """A seeded dynamic 25-fruit scene (p=0.2 of needing two attempts)."""
    return with_retries(uniform_scene(paper, 25, np.random.default_rng(7)), np.random.default_rng(8), 0.5)
