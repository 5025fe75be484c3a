"""The exact planner: equal to exhaustive enumeration of every plan, and honest when stopped."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxEvaluations, MaxIterations, MaxRuntime, MultipleCriteria
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan_run import run_plan_from
from harvestplan.util.jit import njit

from planner_helpers import static_scene


@njit(cache=True)
def _best_of(plans_f, plans_a, plans_l, s, k_max):  # noqa: ANN001, ANN202
    best = np.inf
    for p in range(plans_f.shape[0]):
        best = min(best, run_plan_from(s, plans_f[p], plans_a[p], plans_l[p], k_max))
    return best


def exhaustive_optimum(state: PlanningState) -> float:
    """The smallest simulated makespan over every plan (each fruit: any arm that reaches it, any order per group)."""
    fruits = state.open_fruits().tolist()
    arms = [np.flatnonzero(state.reach[f]).tolist() for f in fruits]
    G, n = state.num_groups, len(fruits)
    pf, pa, pl = [], [], []
    for choice in itertools.product(*arms):
        per_group = [[(f, a) for f, a in zip(fruits, choice) if state.arm_group[a] == g] for g in range(G)]
        for orders in itertools.product(*(itertools.permutations(q) for q in per_group)):
            qf = np.full((G, max(n, 1)), -1, np.int64)
            qa = np.full((G, max(n, 1)), -1, np.int64)
            for g, q in enumerate(orders):
                for i, (f, a) in enumerate(q):
                    qf[g, i], qa[g, i] = f, a
            pf.append(qf)
            pa.append(qa)
            pl.append([len(q) for q in orders])
    return float(_best_of(np.array(pf), np.array(pa), np.array(pl, dtype=np.int64), state.kernel, state.k_max))


# fruits anywhere in the paper robot's reach, the shared band included (x, y, z in metres)
fruit = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(0.0, 2.0))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(fruit, min_size=1, max_size=6))
def test_exact_equals_exhaustive_enumeration(robot, points):
    """On scenes of up to 6 fruits the proven optimum equals the best of all plans, and is the plan's makespan."""
    scene = Scene(np.array(points))
    state = PlanningState.from_scene(robot, scene)
    out = get_planner("exact", warm_start_iterations=0).solve(robot, scene, seed=0)
    assert out.info["optimal"]
    if len(state.open_fruits()) == 0:
        return
    expected = exhaustive_optimum(state)
    assert abs(out.info["optimum_s"] - expected) < 1e-6
    assert abs(out.result.makespan_s - expected) < 1e-6
    assert abs(out.lower_bound_s - expected) < 1e-6


def test_stopped_search_says_so_and_keeps_a_valid_bound(robot):
    """Out of budget, exact reports it, returns a complete plan and a bound no larger than its makespan."""
    scene = static_scene(robot, 14, 3)
    out = get_planner("exact", chunk_nodes=50).solve(robot, scene, seed=0, stop=MaxIterations(2))
    assert not out.info["optimal"] and out.info["status"] == "STOPPED"
    assert "optimum_s" not in out.info
    assert out.result.remaining == 0
    assert 0 < out.lower_bound_s <= out.result.makespan_s + 1e-9


def test_node_bound_never_exceeds_the_optimum(robot):
    """The root's bound and the reported bound are below the optimum on small seeded scenes."""
    for seed in range(3):
        scene = static_scene(robot, 5, 100 + seed)
        state = PlanningState.from_scene(robot, scene)
        out = get_planner("exact").solve(robot, scene, seed=0, stop=MaxIterations(0))
        assert out.lower_bound_s <= exhaustive_optimum(state) + 1e-9


def test_interpreted_pieces_give_the_same_search(robot, monkeypatch):
    """Without numba a chunk runs in pieces (a runtime stop is checked between them): same nodes, plan and bound."""
    from harvestplan.planners import exact

    scene = static_scene(robot, 12, 5)

    def run(stop) -> tuple:  # noqa: ANN001
        out = get_planner("exact", chunk_nodes=600, warm_start_iterations=2).solve(robot, scene, seed=0, stop=stop)
        return out.info["nodes"], out.result.makespan_s, out.lower_bound_s, out.plan.to_arrays()[0].tolist()

    def stops() -> tuple:
        return MultipleCriteria([MaxIterations(2), MaxRuntime(3600)]), MultipleCriteria([MaxEvaluations(900), MaxRuntime(3600)])

    whole = [run(s) for s in stops()]
    monkeypatch.setattr(exact, "compiled", lambda: False)
    monkeypatch.setattr(exact, "INTERPRETED_CHECK_NODES", 7)
    assert [run(s) for s in stops()] == whole
    assert whole[0][0] == 1200 and 0 < whole[1][0] < 600  # the evaluation stop ended the first chunk early
