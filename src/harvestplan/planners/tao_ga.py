"""tao-ga: the double-chromosome GA of the paper's ref. [32] (Tao et al.), with its MTSP fitness.

Tao et al. model multi-arm picking as a multiple travelling salesman problem with
asynchronous, overlapping zones and solve it with a double-chromosome GA; the paper
(Sec. 4.2) compares against it with population 50, 500 iterations, crossover 0.8 and
mutation 0.3 (the defaults of :class:`harvestplan.planners.genetic.GAParams`).

Chromosomes and operators are those of :mod:`harvestplan.planners.genetic`: chromosome 1
is a visiting order of the fruits, chromosome 2 the arm of each fruit; a group alternates
between its arms' sequences.

**Fitness: the MTSP model with per-group alternation.** Each arm is a salesman; its tour
costs the eq. 5 pick times, where the approach (eq. 4: x of the arm and z of its beam
together, timed by :func:`harvestplan.robot.kinematics.axis_time`) starts from the arm's
previous fruit (its ready pose at first) and the beam's previous height. Overlap within a
group is modelled the way [32] and Fig. 2e describe: the beam is serialised over AEG
stages (the next AEG of a group starts when the previous grasp ends) while RP stages
overlap with the sibling's next AEG; an arm starts a new approach only after its own
placement. So for each group, in queue order::

    start    = max(beam free, arm free)
    grasp_end = start + t_approach + t_extend + t_grasp        # beam free again
    place_end = grasp_end + t_extend + t_place                 # arm free again

and the fitness is the largest placement end over the groups. The model ignores what the
full simulator adds (sibling avoidance along x, the other beam's blocking and pushing along
z, waits for moving beams), which is why the GA's plan then behaves worse in the full
simulator than its fitness predicts: the gap the paper's comparison shows. The final plan
is executed in the full simulator (as the paper compares) and, by default, not replanned
(see :mod:`harvestplan.planners.replan`).

Speed: the whole fitness loop is numba; 50 fruits x 50 individuals x 500 generations take
a fraction of a second (benchmarks/bench_planners.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.planners.genetic import GAParams, decode, random_population, reach_table, run_ga
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.plan import Plan
from harvestplan.util.jit import njit


@njit(cache=True)
def mtsp_makespan(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, pos: np.ndarray, rp: np.ndarray,
                  arm_x0: np.ndarray, arm_free0: np.ndarray, beam_z0: np.ndarray, beam_free0: np.ndarray) -> float:
    """The MTSP-model makespan of a plan in kernel form (see the module docstring)."""
    vx, vy, vz = ks.speeds_mps(rp)
    ax, ay, az = ks.accels_mps2(rp)
    t_grasp, t_place = ks.grasp_place_s(rp)
    x = arm_x0.copy()
    arm_free = arm_free0.copy()
    end = 0.0
    for g in range(ql.shape[0]):
        z = beam_z0[g]
        beam = beam_free0[g]
        for i in range(ql[g]):
            f, a = qf[g, i], qa[g, i]
            t_app = max(axis_time(pos[f, 0] - x[a], vx, ax), axis_time(pos[f, 2] - z, vz, az))
            t_ext = axis_time(pos[f, 1], vy, ay)
            start = max(beam, arm_free[a])
            beam = start + t_app + t_ext + t_grasp
            arm_free[a] = beam + t_ext + t_place
            x[a] = pos[f, 0]
            z = pos[f, 2]
            end = max(end, arm_free[a])
    return end


@njit(cache=True)
def mtsp_fitness(order: np.ndarray, assign: np.ndarray, arm_group: np.ndarray, grp_off: np.ndarray,
                 pos: np.ndarray, rp: np.ndarray, arm_x0: np.ndarray, arm_free0: np.ndarray,
                 beam_z0: np.ndarray, beam_free0: np.ndarray) -> np.ndarray:
    """MTSP makespans of a population ``order [P, m]``, ``assign [P, n]`` -> ``[P]``."""
    p, m = order.shape
    num_groups = grp_off.shape[0] - 1
    qf = np.empty((num_groups, max(m, 1)), dtype=np.int64)
    qa = np.empty((num_groups, max(m, 1)), dtype=np.int64)
    ql = np.zeros(num_groups, dtype=np.int64)
    fit = np.empty(p)
    for i in range(p):
        decode(order[i], assign[i], arm_group, grp_off, qf, qa, ql)
        fit[i] = mtsp_makespan(qf, qa, ql, pos, rp, arm_x0, arm_free0, beam_z0, beam_free0)
    return fit


def mtsp_start(state: PlanningState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(arm_x0 [A], arm_free0 [A], beam_z0 [G], beam_free0 [G])`` of the MTSP model from a state."""
    now, k = state.now_s, state.kernel
    return (ks.arm_xs(k).copy(), np.maximum(ks.arm_avails_s(k), now),
            ks.beam_zs(k).copy(), np.maximum(ks.group_helds_s(k), now))


def ga_plan(state: PlanningState, fitness, params: GAParams, rng: np.random.Generator,  # noqa: ANN001
            stop: StoppingCriterion | None, seed_queues: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
            ) -> tuple[Plan, dict[str, Any]]:
    """Run the GA on ``state`` with a batch ``fitness`` and decode its best individual."""
    fruits = state.open_fruits()
    n = state.num_fruits
    arms, count = reach_table(state.reach, fruits)
    order, assign = random_population(fruits, n, arms, count, params.population, rng)
    if seed_queues is not None and len(fruits):
        order[0], assign[0] = queues_to_chromosomes(*seed_queues, n)
    res = run_ga(order, assign, fitness, arms, count, params, rng, stop)
    qf, qa, ql = decode_one(res.order, res.assign, state)
    info = {"generations": res.generations, "fitness_s": res.fitness, "history_s": res.history}
    return plan_from_arrays(qf, qa, ql), info


def decode_one(order: np.ndarray, assign: np.ndarray, state: PlanningState) -> tuple[np.ndarray, ...]:
    """Kernel-form plan ``(qf, qa, ql)`` of one individual."""
    m = max(len(order), 1)
    qf = np.full((state.num_groups, m), -1, dtype=np.int64)
    qa = np.full((state.num_groups, m), -1, dtype=np.int64)
    ql = np.zeros(state.num_groups, dtype=np.int64)
    decode(order, assign, state.arm_group, state.grp_off, qf, qa, ql)
    return qf, qa, ql


def queues_to_chromosomes(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """An individual whose arm sequences are those of a plan (group queues concatenated)."""
    order = [int(qf[g, i]) for g in range(len(ql)) for i in range(int(ql[g]))]
    assign = np.full(n, -1, dtype=np.int64)
    for g in range(len(ql)):
        for i in range(int(ql[g])):
            assign[qf[g, i]] = qa[g, i]
    return np.array(order, dtype=np.int64), assign


class GAPlanner(StatePlanner):
    """Common constructor of the two GA planners (tao-ga, sim-ga).

    One iteration of ``stop`` is one generation; its evaluations are the individuals scored.
    The GA ends after ``iterations`` generations or earlier when ``stop`` says so.

    Args:
        population, iterations, p_crossover, p_mutation, num_elite: GA parameters
            (defaults: the paper's, Sec. 4.2).
    """

    def __init__(self, population: int = 50, iterations: int = 500, p_crossover: float = 0.8,
                 p_mutation: float = 0.3, num_elite: int = 2) -> None:
        self.params = GAParams(population, iterations, p_crossover, p_mutation, num_elite)


class TaoGAPlanner(GAPlanner):
    """The double-chromosome GA of ref. [32] with the MTSP fitness (module docstring)."""

    name = "tao-ga"

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        x0, af0, z0, bf0 = mtsp_start(state)
        pos, rp, ag, go = state.pos, state.rp, state.arm_group, state.grp_off

        def fitness(order: np.ndarray, assign: np.ndarray) -> np.ndarray:
            return mtsp_fitness(order, assign, ag, go, pos, rp, x0, af0, z0, bf0)

        return ga_plan(state, fitness, self.params, rng, stop)


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile the GA's kernels (:mod:`harvestplan.planners.warmup`)."""
    TaoGAPlanner(population=4, iterations=1).plan_state(PlanningState.from_scene(robot, scene), np.random.default_rng(0), None)
