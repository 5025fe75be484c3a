"""Beam gaps with beam sharing: every simulated run keeps them, and the bounds built on them stay below optima."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.planners.cpsat import solve_relaxation
from harvestplan.planners.cpsat_model import relaxation, setup_load_bound
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene

from planner_helpers import proven_optimum, summed_over_runs

FAMILIES = ("uniform", "clumps", "overlap", "clustered", "dense")


def _check_gaps(robot, scene, result) -> tuple[int, int]:  # noqa: ANN001
    """Assert each group's consecutive picks keep the least beam gap; returns (pairs checked, pairs above z travel)."""
    rel = relaxation(PlanningState.from_scene(robot, scene))
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    pos = np.asarray(scene.positions_m)
    checked, sharing = 0, 0
    for g in range(robot.num_groups):
        picks = sorted((a for a in result.trace.attempts if int(robot.arm_group[a.arm_id]) == g),
                       key=lambda a: a.start_s)
        for prev, nxt in zip(picks, picks[1:]):
            e_j = axis_time(float(pos[nxt.fruit_id, 1]), robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2)
            ext_start = nxt.grasp_end_s - robot.t_grasp_s - e_j
            gap = rel.beam_gap_s[g, index[prev.fruit_id], index[nxt.fruit_id]]
            assert ext_start - prev.grasp_end_s >= gap - 1e-6, (g, prev, nxt, gap)
            checked += 1
            sharing += int(gap > rel.setup_s[index[prev.fruit_id], index[nxt.fruit_id]] + 1e-3)
    return checked, sharing


@pytest.mark.parametrize("family", FAMILIES)
def test_simulated_runs_keep_the_beam_gaps(robot, family):
    """In random, greedy and LNS runs, each pick starts its extension at least the least beam gap after the group's previous grasp."""
    checked, sharing = summed_over_runs(robot, family, _check_gaps, seeds=4, size=lambda s: 6 + 3 * s, rng_base=9100)
    assert checked > 50 and sharing > 5  # the beam-sharing terms were exercised


fruit = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(0.0, 2.0))
clump = st.tuples(st.floats(0.3, 0.6), st.floats(0.05, 0.30), st.floats(0.7, 1.3))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(fruit, clump), min_size=2, max_size=6))
def test_bounds_below_the_exact_optimum(robot, points):
    """On scenes of up to 6 fruits (many close together in x) the setup load bound and the CP bound are <= the proven optimum."""
    scene = Scene(np.array(points))
    state = PlanningState.from_scene(robot, scene)
    opt = proven_optimum(robot, scene)
    assert setup_load_bound(relaxation(state)) <= opt + 1e-6
    cp = solve_relaxation(state, None, num_workers=1, seed=0, deterministic_time=0.5)
    assert cp.lower_bound_s <= opt + 1e-6


@pytest.mark.parametrize("family", ("clumps", "overlap"))
def test_bound_below_best_known_on_larger_scenes(robot, family):
    """At 25 fruits the bound stays below the best plan LNS finds in a few iterations."""
    scene = make_scene(robot, 25, np.random.default_rng(9200), family)
    state = PlanningState.from_scene(robot, scene)
    lns = get_planner("lns").solve(robot, scene, seed=0, stop=MaxIterations(20)).result.makespan_s
    assert setup_load_bound(relaxation(state)) <= lns + 1e-6


def _check_second_order(robot, scene, result) -> tuple[int, int]:  # noqa: ANN001
    """Assert lemma 26 on every consecutive pair of each 2-arm group; returns (pairs checked, pairs it raises)."""
    from harvestplan.planners.arm_rests import pushed_rest_m, second_order_gap_s, second_order_route_s

    rel = relaxation(PlanningState.from_scene(robot, scene))
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    checked, raised = 0, 0
    for g in range(robot.num_groups):
        lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
        picks = sorted((a for a in result.trace.attempts if int(robot.arm_group[a.arm_id]) == g), key=lambda a: a.start_s)
        rest = {lo: float(rel.arm_x0[lo]), hi - 1: float(rel.arm_x0[hi - 1])}
        for k, pick in enumerate(picks):
            b, j = pick.arm_id, index[pick.fruit_id]
            moves = [m for m in result.trace.moves if m.axis == "x" and m.entity == b and m.start_s == pick.start_s
                     and abs(m.to_m - rel.pos[j, 0]) < 1e-9]
            assert abs((moves[0].from_m if moves else rel.pos[j, 0]) - rest[b]) < 1e-6, (g, k, rest, moves)
            if k > 0:
                prev, i = picks[k - 1], index[picks[k - 1].fruit_id]
                ext_start = pick.grasp_end_s - robot.t_grasp_s - float(rel.ext_s[j])
                gap2 = second_order_gap_s(rel, g, i, j, prev.arm_id, b, rest[b])
                assert ext_start - prev.grasp_end_s >= gap2 - 1e-6, (g, k, gap2)
                checked += 1
                raised += int(gap2 > rel.beam_gap_s[g, i, j] + 0.1)
            other = hi - 1 if b == lo else lo
            rest[b], rest[other] = float(rel.pos[j, 0]), pushed_rest_m(lo, b, float(rel.pos[j, 0]), rest[other], rel.d_x_m)
        if picks:
            last = picks[-1].grasp_end_s + float(rel.tail_s[index[picks[-1].fruit_id]])
            assert second_order_route_s(rel, g, [index[a.fruit_id] for a in picks]) <= last + 1e-6
    return checked, raised


@pytest.mark.parametrize("family", FAMILIES)
def test_simulated_runs_keep_the_second_order_gaps(robot, family):
    """Lemma 26: arms rest where the pushes put them, and each pick's gap covers the arm's travel from that rest."""
    checked, raised = summed_over_runs(robot, family, _check_second_order, seeds=3, size=lambda s: 6 + 3 * s,
                                       rng_base=9300)
    assert checked > 30 and raised > 3  # the other arm's travel was charged above item 19
