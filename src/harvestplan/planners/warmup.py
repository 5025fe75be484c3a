"""Compile (or load from numba's on-disk cache) every planning kernel before a clock starts.

Numba compiles a function on its first call; with ``cache=True`` later processes load the
machine code from ``__pycache__`` instead, which still takes a moment. :func:`warm_up` makes
those first calls on a tiny scene, once per process, so that no planner counts compilation
in its calculation time or spends its budget on it (a fresh install showed greedy "calc
10 s" before). Every planner's ``solve`` calls it before starting its clock. Without numba
(the core install without ``[fast]``) there is nothing to compile and it does nothing.
"""

from __future__ import annotations

import logging
import time

import numpy as np

_log = logging.getLogger(__name__)
_DONE = False

# three fruits: one per exclusive band of the paper robot and one in the shared band
_POSITIONS_M = ((0.3, 0.1, 0.4), (0.8, 0.15, 1.0), (0.5, 0.2, 1.6))


def warm_up() -> None:
    """Run every planning kernel once on a tiny scene (only the first call does anything)."""
    global _DONE
    if _DONE:
        return
    _DONE = True
    from harvestplan.util.jit import compiled

    if not compiled():  # interpreted kernels (no numba): nothing to compile
        return
    t0 = time.perf_counter()
    from harvestplan.planners import exact_search, greedy, lns, sim_ga, tao_ga
    from harvestplan.planners.base import run_online
    from harvestplan.planners.state import PlanningState
    from harvestplan.planners.stop import MaxIterations
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.scene import Scene

    robot = paper_robot()
    scene = Scene(np.array(_POSITIONS_M), name="warm-up")
    state = PlanningState.from_scene(robot, scene)
    rng = np.random.default_rng(0)
    qf, qa, ql, _ = greedy.greedy_plan(state)
    state.makespan(qf, qa, ql)
    lns.improve(state, qf, qa, ql, rng, MaxIterations(1), batch=8)
    for ga in (tao_ga.TaoGAPlanner(population=4, iterations=1), sim_ga.SimGAPlanner(population=4, iterations=1)):
        ga.plan_state(state, rng, None)
    exact_search.warm_up_kernels(state)
    run_online(greedy.GreedyPlanner(), robot, scene)
    _log.info("planning kernels ready in %.2f s (compilation or cache load, not counted)", time.perf_counter() - t0)
