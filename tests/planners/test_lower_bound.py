"""The CP-SAT relaxation's lower bound: never above any simulated complete run, nor the optimum."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from harvestplan.planners.cpsat import analytic_bound, lower_bound, relaxation, solve_relaxation
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.scene.generators import make_scene

from planner_helpers import FAST_OPTIONS

BOUND_PLANNERS = ["random", "nearest", "greedy", "greedy-plan", "tao-ga", "sim-ga", "lns"]
TINY_OPTIONS = {**FAST_OPTIONS, "tao-ga": {"population": 10, "iterations": 20},
                "sim-ga": {"population": 8, "iterations": 8}, "lns": {"time_limit_s": 0.01}}


@pytest.mark.parametrize("block", range(4))
def test_bound_below_every_planner(robot, block):
    """On 100 random static scenes (25 per block) the bound is <= every planner's simulated makespan."""
    for k in range(25):
        seed = 100 * block + k
        rng = np.random.default_rng(seed)
        scene = make_scene(robot, int(rng.integers(1, 16)), rng, "clustered" if k % 2 else "uniform")
        lb = lower_bound(robot, scene, time_limit_s=0.2)
        for name in BOUND_PLANNERS:
            res = get_planner(name, **TINY_OPTIONS.get(name, {})).solve(robot, scene, seed=seed).result
            assert res.remaining == 0
            assert lb.lower_bound_s <= res.makespan_s + 1e-6, (seed, name, lb, res.makespan_s)


def _optimum(robot, scene) -> float:
    """Exhaustive optimum: every arm assignment, every order of each group queue."""
    state = PlanningState.from_scene(robot, scene)
    fruits = state.open_fruits()
    options = [np.flatnonzero(state.reach[f]).tolist() for f in fruits]
    num_groups, best = robot.num_groups, np.inf
    length = max(len(fruits), 1)
    for arms in itertools.product(*options):
        groups = [[(f, a) for f, a in zip(fruits, arms) if robot.arm_group[a] == g] for g in range(num_groups)]
        for perms in itertools.product(*(itertools.permutations(q) for q in groups)):
            qf = np.full((num_groups, length), -1, dtype=np.int64)
            qa = np.full((num_groups, length), -1, dtype=np.int64)
            for g, q in enumerate(perms):
                for i, (f, a) in enumerate(q):
                    qf[g, i], qa[g, i] = f, a
            ql = np.array([len(q) for q in perms], dtype=np.int64)
            best = min(best, state.makespan(qf, qa, ql))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_bound_below_exhaustive_optimum(robot, seed):
    """On tiny scenes (n <= 5) the bound is <= the true optimum found by enumeration."""
    rng = np.random.default_rng(5000 + seed)
    n = 5 if seed < 3 else int(rng.integers(1, 5))
    scene = make_scene(robot, n, rng, "clustered" if seed % 2 else "uniform")
    lb = lower_bound(robot, scene, time_limit_s=1.0)
    opt = _optimum(robot, scene)
    assert lb.lower_bound_s <= opt + 1e-6
    assert lb.lower_bound_s >= 0.5 * opt  # and it is not trivial


def test_analytic_bound_below_cp_bound_on_solved_model(robot):
    """When CP-SAT proves optimality, its bound is at least the analytic one (which it also enforces)."""
    scene = make_scene(robot, 6, np.random.default_rng(1))
    state = PlanningState.from_scene(robot, scene)
    # a deterministic work limit on one worker (no wall clock): the same outcome under any load
    lb = solve_relaxation(state, None, num_workers=1, seed=0, deterministic_time=5.0)
    rel = relaxation(state)
    assert lb.status == "OPTIMAL" and lb.cp_bound_s >= analytic_bound(rel) - 1e-3
