"""sim-ga: the double-chromosome GA of ref. [32] with the simulator as its fitness.

Chromosomes, decoding and operators are those of :mod:`harvestplan.planners.genetic`
(and :mod:`harvestplan.planners.tao_ga`); only the fitness differs: each individual's plan
is run by :func:`harvestplan.sim.plan_run.run_plan_from` from the planning state (what
:class:`harvestplan.sim.plan.FastPlanEvaluator` does), so waits, sibling avoidance and
the other beam's blocking are all counted. One individual of the first generation is the
greedy plan (:mod:`harvestplan.planners.greedy`), so the GA never ends worse than greedy
on the planner's own (public) view of the scene.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.planners.genetic import decode
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.tao_ga import GAPlanner, ga_plan
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import Plan
from harvestplan.sim.plan_run import run_plan_from
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import njit


@njit(cache=True)
def sim_fitness(order: np.ndarray, assign: np.ndarray, s: KernelState, k_max: int) -> np.ndarray:
    """Simulated makespans of a population ``order [P, m]``, ``assign [P, n]`` -> ``[P]``."""
    p, m = order.shape
    grp_off, arm_group = s.grp_off, s.arm_group
    num_groups = grp_off.shape[0] - 1
    qf = np.empty((num_groups, max(m, 1)), dtype=np.int64)
    qa = np.empty((num_groups, max(m, 1)), dtype=np.int64)
    ql = np.zeros(num_groups, dtype=np.int64)
    fit = np.empty(p)
    for i in range(p):
        decode(order[i], assign[i], arm_group, grp_off, qf, qa, ql)
        fit[i] = run_plan_from(s, qf, qa, ql, k_max)
    return fit


class SimGAPlanner(GAPlanner):
    """The GA of ref. [32] with simulator fitness, seeded with the greedy plan (parameters: :class:`GAPlanner`)."""

    name = "sim-ga"

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        def fitness(order: np.ndarray, assign: np.ndarray) -> np.ndarray:
            return sim_fitness(order, assign, state.kernel, state.k_max)

        seed = greedy_plan(state)[:3]
        return ga_plan(state, fitness, self.params, rng, stop, seed_queues=seed)


class TaoGACoopPlanner(GAPlanner):
    """tao-ga with a fitness that follows ref. [32]'s cooperation rules, evaluated by the simulator kernel.

    [32] plans asynchronous picking in overlapping zones: a group waits while the other
    group's beam holds the shared space, and a sibling in the way moves aside. The
    closest defensible reading is to score each individual by running its plan through
    the simulator kernel (:func:`sim_fitness`), which applies exactly those rules (and no
    others). Unlike ``sim-ga`` nothing is seeded: the first generation is random, as in
    [32]; population, iterations and rates are the paper's (Sec. 4.2), and it always runs the
    500 iterations: a stop rule passed to ``solve`` is ignored (like [32], it is not an
    anytime planner; its calc time is what the 500 iterations cost).
    """

    name = "tao-ga-coop"

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        def fitness(order: np.ndarray, assign: np.ndarray) -> np.ndarray:
            return sim_fitness(order, assign, state.kernel, state.k_max)

        return ga_plan(state, fitness, self.params, rng, None)


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile the simulator-fitness GA's kernels (:mod:`harvestplan.planners.warmup`)."""
    SimGAPlanner(population=4, iterations=1).plan_state(PlanningState.from_scene(robot, scene), np.random.default_rng(0), None)
