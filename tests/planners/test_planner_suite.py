"""Every registered planner: completion, dynamic runs, reproducibility, reach."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.planners.genetic import random_population, reach_table
from harvestplan.planners.registry import available_planners, get_planner
from harvestplan.planners.replan import ReplanPlanner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.tao_ga import TaoGAPlanner, decode_one, mtsp_fitness, mtsp_start
from harvestplan.sim.plan import FastPlanEvaluator

from planner_helpers import FAST_OPTIONS, dynamic_scene, static_scene

# the non-learned planners (learned ones need a trained policy file; the learning tests cover them)
NAMES = sorted(n for n in available_planners() if not n.startswith("ppo"))


@pytest.mark.parametrize("name", NAMES)
def test_static_25_fruits_all_picked(robot, name):
    """Each planner picks every reachable fruit of a static 25-fruit scene."""
    scene = static_scene(robot, 25, 7)
    out = get_planner(name, **FAST_OPTIONS.get(name, {})).solve(robot, scene, seed=0)
    assert out.result.remaining == 0
    assert out.result.makespan_s > 0 and not out.result.truncated
    assert out.planner == name


@pytest.mark.parametrize("name", NAMES)
def test_dynamic_25_fruits_runs(robot, name):
    """Each planner runs a dynamic scene (retries) to the end without truncation."""
    scene = dynamic_scene(robot, 25, 8)
    out = get_planner(name, **FAST_OPTIONS.get(name, {})).solve(robot, scene, seed=0)
    assert not out.result.truncated
    assert out.result.picked + out.result.remaining + out.result.invalid == scene.num_fruits


@pytest.mark.parametrize("name", ["random", "greedy", "greedy-plan", "tao-ga", "sim-ga", "tao-ga-replan"])
def test_same_seed_same_result(robot, name):
    """The same seed gives the same plan and makespan."""
    scene = dynamic_scene(robot, 20, 9)
    a = get_planner(name, **FAST_OPTIONS.get(name, {})).solve(robot, scene, seed=3)
    b = get_planner(name, **FAST_OPTIONS.get(name, {})).solve(robot, scene, seed=3)
    assert a.result.makespan_s == b.result.makespan_s and a.plan == b.plan


@pytest.mark.parametrize("name", ["tao-ga", "sim-ga", "lns", "cpsat", "greedy-plan"])
def test_plans_respect_reach(robot, name):
    """Every planned pick uses an arm that can reach its fruit, in that arm's group queue."""
    scene = static_scene(robot, 30, 11)
    reach = robot.reach_matrix(scene.positions_m)
    out = get_planner(name, **FAST_OPTIONS.get(name, {})).solve(robot, scene, seed=1)
    for g, q in enumerate(out.plan.queues):
        for f, a in q:
            assert reach[f, a] and robot.arm_group[a] == g


def test_ga_population_respects_reach(robot):
    """Random GA individuals assign only reachable arms and decode to a complete plan."""
    scene = static_scene(robot, 40, 12)
    state = PlanningState.from_scene(robot, scene)
    fruits = state.open_fruits()
    arms, count = reach_table(state.reach, fruits)
    order, assign = random_population(fruits, scene.num_fruits, arms, count, 30, np.random.default_rng(0))
    assert np.all(state.reach[fruits[:, None], assign[:, fruits].T])
    qf, qa, ql = decode_one(order[0], assign[0], state)
    assert sorted(qf[qf >= 0].tolist()) == sorted(fruits.tolist()) and ql.sum() == len(fruits)
    fit = mtsp_fitness(order, assign, state.arm_group, state.grp_off, state.pos, state.rp, *mtsp_start(state))
    assert fit.shape == (30,) and np.all(fit > 0)


def test_tao_ga_improves_its_fitness(robot):
    """The GA's best MTSP fitness never gets worse over the generations and improves on random."""
    scene = static_scene(robot, 30, 13)
    _, info = TaoGAPlanner(iterations=100).plan(robot, scene, np.random.default_rng(0), None)
    h = info["history_s"]
    assert all(b <= a + 1e-9 for a, b in zip(h, h[1:])) and h[-1] < h[0]


def test_replan_false_equals_fixed_plan(robot):
    """ReplanPlanner(replan=False) reproduces the offline planner's fixed-plan execution."""
    scene = dynamic_scene(robot, 25, 14)
    base = TaoGAPlanner(population=20, iterations=50)
    a = base.solve(robot, scene, seed=2)
    b = ReplanPlanner(base, replan=False).solve(robot, scene, seed=2)
    assert a.result.makespan_s == b.result.makespan_s and a.result.remaining == b.result.remaining


def test_replanning_leaves_fewer_fruits(robot):
    """In dynamic scenes, replanning leaves fewer fruits on the tree than the fixed GA plan."""
    fixed = replanned = 0
    for seed in range(4):
        scene = dynamic_scene(robot, 25, 20 + seed, p=0.3)
        fixed += get_planner("tao-ga", **FAST_OPTIONS["tao-ga"]).solve(robot, scene, seed=seed).result.remaining
        replanned += get_planner("tao-ga-replan", **FAST_OPTIONS["tao-ga"]).solve(robot, scene, seed=seed).result.remaining
    assert replanned < fixed and replanned == 0


def test_offline_prediction_matches_execution(robot):
    """On a static scene the planner's own simulator prediction equals the executed makespan."""
    scene = static_scene(robot, 25, 15)
    out = get_planner("lns", time_limit_s=0.1).solve(robot, scene, seed=0)
    assert out.info["predicted_makespan_s"] == pytest.approx(out.result.makespan_s)
    assert FastPlanEvaluator(robot, scene).makespan(out.plan) == pytest.approx(out.result.makespan_s)


def test_replan_from_mid_run_state(robot):
    """A plan made from a mid-run simulator state finishes the remaining fruits."""
    from harvestplan.planners.greedy import GreedyPlanner, greedy_plan
    from harvestplan.sim.simulator import Simulator

    scene = static_scene(robot, 20, 16)
    sim = Simulator(robot, scene, record_trace=False)
    pol, rng = GreedyPlanner(), np.random.default_rng(0)
    for _ in range(6):
        sim.decide(*pol.decide(sim, scene.public(), rng))
    state = PlanningState.from_simulator(sim, scene.public())
    qf, qa, ql, ms = greedy_plan(state)
    assert ql.sum() == len(state.open_fruits()) and ms >= sim.makespan_s


def test_tao_ga_coop_fitness_is_the_simulated_makespan():
    """tao-ga-coop scores plans with the simulator kernel: on a static scene its fitness is the executed makespan."""
    import numpy as np

    from harvestplan.planners.registry import get_planner
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.generators import make_scene

    robot = paper_robot()
    scene = make_scene(robot, 15, np.random.default_rng(2))
    out = get_planner("tao-ga-coop", iterations=30).solve(robot, scene, seed=0)
    assert out.result.remaining == 0
    assert out.info["fitness_s"] == pytest.approx(out.result.makespan_s)
