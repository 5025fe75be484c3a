"""Helpers for the planner tests: fast options and seeded scenes."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from harvestplan.robot.description import Robot
from harvestplan.scene.generators import make_scene, with_retries
from harvestplan.scene.scene import Scene

# fruit positions (x, y, z) on the paper robot, for the bounds' hypothesis tests against exact optima
upper = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(1.25, 2.0))  # only the upper group
lower = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(0.0, 0.75))  # only the lower group
band = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(0.8, 1.2))  # both groups

# cheap options per planner so the whole suite stays fast
FAST_OPTIONS: dict[str, dict] = {
    "tao-ga": {"population": 20, "iterations": 60},
    "tao-ga-replan": {"population": 20, "iterations": 60},
    "sim-ga": {"population": 16, "iterations": 20},
    "sim-ga-replan": {"population": 10, "iterations": 10},
    "lns": {"time_limit_s": 0.1},
    "best": {"time_limit_s": 0.2},
    "best-replan": {"time_limit_s": 0.2},
    "cpsat": {"time_limit_s": 0.3},
    "exact": {"time_limit_s": 0.2},
}


def static_scene(robot: Robot, n: int, seed: int) -> Scene:
    """A seeded uniform static scene."""
    return make_scene(robot, n, np.random.default_rng(seed))


def dynamic_scene(robot: Robot, n: int, seed: int, p: float = 0.2) -> Scene:
    """The same layout with the paper's retries (each fruit needs 2 attempts with probability p)."""
    return with_retries(static_scene(robot, n, seed), np.random.default_rng(seed + 1000), p)
