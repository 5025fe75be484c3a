"""Quick speed measurements behind ``harvestplan bench`` (the fuller scripts live in benchmarks/)."""

from __future__ import annotations

import platform
import time
from datetime import datetime, timezone
from typing import Any

import numpy as np

from harvestplan.planners.stop import StoppingCriterion
from harvestplan.robot.description import Robot
from harvestplan.scene.generators import uniform_scene
from harvestplan.sim.plan import FastPlanEvaluator, Plan, execute_plan


def random_plan(robot: Robot, reach: np.ndarray, rng: np.random.Generator) -> Plan:
    """Each fruit to a random arm that reaches it, in random order."""
    seqs: list[list[int]] = [[] for _ in range(robot.num_arms)]
    for f in rng.permutation(len(reach)):
        arms = np.flatnonzero(reach[f])
        if len(arms):
            seqs[int(rng.choice(arms))].append(int(f))
    return Plan.from_arm_sequences(robot, seqs)


def sim_rates(robot: Robot, num_fruits: int, seconds: float = 1.0, seed: int = 0) -> dict[str, float]:
    """Whole-episode rate of a fixed random plan: compiled path and reference path (episodes/s)."""
    rng = np.random.default_rng(seed)
    scene = uniform_scene(robot, num_fruits, rng)
    plan = random_plan(robot, robot.reach_matrix(scene.positions_m), rng)
    ev = FastPlanEvaluator(robot, scene)
    arrays = plan.to_arrays()
    ev.makespan_arrays(*arrays)  # compile
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            ev.makespan_arrays(*arrays)
        n += 100
    fast = n / (time.perf_counter() - t0)
    m, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds / 2 or m == 0:
        execute_plan(robot, scene, plan)
        m += 1
    ref = m / (time.perf_counter() - t0)
    return {"num_fruits": num_fruits, "fast_eps": fast, "fast_us": 1e6 / fast, "reference_eps": ref, "ratio": fast / ref}


def planner_calc_s(robot: Robot, planner: str, num_fruits: int, seed: int = 0,
                   stop: StoppingCriterion | None = None) -> dict[str, Any]:
    """Calculation time and makespan of one planner on one seeded scene (``stop``: None = its default)."""
    from harvestplan.planners.registry import get_planner

    scene = uniform_scene(robot, num_fruits, np.random.default_rng(seed))
    out = get_planner(planner).solve(robot, scene, seed=seed, stop=stop)
    return {"planner": planner, "num_fruits": num_fruits, "calc_s": out.result.planning_time_s,
            "makespan_s": out.result.makespan_s}


def machine_line() -> str:
    """Date and machine, for benchmark records."""
    import os

    return (f"{datetime.now(timezone.utc).isoformat(timespec='seconds')}, {platform.platform()}, "
            f"{os.cpu_count()} cores, python {platform.python_version()}")
