"""Helpers for the planner tests: fast options and seeded scenes."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from hypothesis import strategies as st

from harvestplan.robot.description import Robot
from harvestplan.scene.generators import make_scene, with_retries
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult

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


def simulated_runs(robot: Robot, scene: Scene, seed: int) -> list[tuple[str, SimResult]]:
    """A random, a greedy and a 3-iteration LNS run of ``scene``: the runs every bound's test checks against."""
    from harvestplan.planners.registry import get_planner
    from harvestplan.planners.stop import MaxIterations

    return [(name, get_planner(name).solve(robot, scene, seed=seed, stop=stop).result)
            for name, stop in (("random", None), ("greedy", None), ("lns", MaxIterations(3)))]


def summed_over_runs(robot: Robot, family: str, check: Callable[[Robot, Scene, SimResult], tuple[int, int]], *,
                     seeds: int, size: Callable[[int], int], rng_base: int) -> tuple[int, int]:
    """``check``'s two counts summed over :func:`simulated_runs` of ``seeds`` seeded ``family`` scenes.

    Scene ``seed`` has ``size(seed)`` fruits, drawn with ``default_rng(rng_base + seed)``.
    """
    first, second = 0, 0
    for seed in range(seeds):
        scene = make_scene(robot, size(seed), np.random.default_rng(rng_base + seed), family)
        for _, run in simulated_runs(robot, scene, seed):
            a, b = check(robot, scene, run)
            first, second = first + a, second + b
    return first, second


def proven_optimum(robot: Robot, scene: Scene) -> float:
    """``exact``'s optimal makespan of a small scene, asserting that it proved optimality."""
    from harvestplan.planners.registry import get_planner

    out = get_planner("exact", warm_start_iterations=0).solve(robot, scene, seed=0)
    assert out.info["optimal"]
    return float(out.info["optimum_s"])
