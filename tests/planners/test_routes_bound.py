"""The beams' routing relaxation (model="routes", docs/lower_bound.md item 25; planners/cpsat_routes.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.planners.cpsat import orders_to_plan, solve_relaxation
from harvestplan.planners.cpsat_model import floor_ms, relaxation
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene

from planner_helpers import band, lower, proven_optimum, simulated_runs, upper

pytest.importorskip("ortools")



def _fixed_status(robot, scene, result) -> str:  # noqa: ANN001
    """Solve the routes model with a simulated run's routes fixed and ``C <= floor(makespan)``."""
    from ortools.sat.python import cp_model

    from harvestplan.planners.cpsat_routes import RoutesModel
    from harvestplan.planners.root_bounds import relaxation_bound

    rel = relaxation(PlanningState.from_scene(robot, scene))
    rm = RoutesModel(rel, relaxation_bound(rel))
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    for g in range(robot.num_groups):
        lo, hi = int(robot.group_arm_offsets[g]), int(robot.group_arm_offsets[g + 1])
        picks = [index[a.fruit_id] for a in sorted(result.trace.attempts, key=lambda a: a.start_s)
                 if lo <= a.arm_id < hi]
        for i, j in zip([-1, *picks], [*picks, -1], strict=True):
            if picks:
                rm.model.add(rm.arcs[g][i, j] == 1)
    rm.model.add(rm.makespan <= floor_ms(result.makespan_s) + 1)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.max_deterministic_time = 5.0
    return solver.status_name(solver.solve(rm.model))


@pytest.mark.parametrize("seed", range(6))
def test_simulated_runs_fit_the_routes(robot, seed):  # noqa: ANN001
    """Random, greedy and LNS runs, their group routes fixed into the model, keep it feasible at their makespan."""
    rng = np.random.default_rng(7300 + seed)
    scene = make_scene(robot, int(rng.integers(6, 16)), rng, ("overlap", "clumps", "uniform")[seed % 3])
    for name, res in simulated_runs(robot, scene, seed):
        assert _fixed_status(robot, scene, res) in ("OPTIMAL", "FEASIBLE"), (seed, name)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(upper, upper, lower, band, band), min_size=2, max_size=6))
def test_routes_bound_below_the_exact_optimum(robot, points):  # noqa: ANN001
    """On scenes of up to 6 fruits (one-group and shared-band fruits) the bound is <= exact's proven optimum."""
    scene = Scene(np.array(points))
    opt = proven_optimum(robot, scene)
    out = solve_relaxation(PlanningState.from_scene(robot, scene), None, 1, 0, model="routes", deterministic_time=5.0)
    assert out.lower_bound_s <= opt + 1e-6


@pytest.mark.parametrize("family", ("uniform", "clumps"))
def test_routes_give_a_plan_and_a_bound_below_it(robot, family):  # noqa: ANN001
    """At 20 fruits the routes cover every fruit once, and the bound is at most their plan's and LNS's makespan."""
    scene = make_scene(robot, 20, np.random.default_rng(9500), family)
    state = PlanningState.from_scene(robot, scene)
    out = solve_relaxation(state, None, 1, 0, model="routes", deterministic_time=5.0)
    assert sorted(f for order in out.orders for f in order) == sorted(state.open_fruits().tolist())
    plan_ms = state.makespan(*orders_to_plan(state, out.orders))
    lns = get_planner("lns").solve(robot, scene, seed=0, stop=MaxIterations(5)).result.makespan_s
    assert out.analytic_s <= out.lower_bound_s <= min(plan_ms, lns) + 1e-6
