"""Greedy earliest-finish list scheduling with a one-step lookahead, timed by the simulator.

Whenever a group waits (Algorithm 1), every available (fruit, arm) of that group is tried:
the simulator kernel's :func:`harvestplan.sim.core.commit` is run on scratch copies of the
state, which gives the exact start (after every wait and avoidance move), grasp end and
placement end of that pick. Since the beam is held until the grasp ends and the group's
next decision comes then, the **grasp end** is what limits a group's throughput, so:

1. the ``lookahead`` best candidates by grasp end are each extended by the best follow-up
   pick of the same group (committed on a second scratch copy, at the first pick's grasp
   end); a candidate's score is the follow-up's grasp end (its own, when nothing follows);
2. ties (within 1 ms) go to the earlier placement end, then to the lower fruit id.

Under continuous platform motion (docs/model.md sec. 9) the rule is the same: an earlier
"fruit leaving reach within 30 s goes first" rule cost 5-10 % of the fruit/s at the same share
picked and was removed (docs/rows.md).

The same rule is an online planner (:class:`GreedyPlanner`, deciding on the live simulator)
and a whole-plan constructor (:func:`greedy_queues`, used to start searches and to replan).
Everything runs in numba; a 50-fruit plan takes a few milliseconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.planners.base import OnlinePlanner, run_online
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core, trial
from harvestplan.sim import state as ks
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import njit

TIE_S = 1e-3


@njit(cache=True)
def _follow_up(s: KernelState, g: int, f0: int, a0: int, t: float, out: np.ndarray, cf: np.ndarray, ca: np.ndarray,
               cg: np.ndarray, cp: np.ndarray) -> float:
    """Grasp end of the best next pick of group ``g`` after committing (f0, a0); inf when none.

    ``cf .. cp`` are candidate buffers (scratch, as for :func:`harvestplan.sim.trial.trial_picks`).
    """
    first = ks.scratch_of(s)  # shares fruit_i with s
    old = ks.fruit_in_flight(s, f0)
    core.commit(first, g, f0, a0, t, out)  # marks f0 in flight: not a candidate for the follow-up
    t1 = core.out_grasp_end_s(out)
    ks.forget_attempt(first, g)  # the first pick's outcome is known at its grasp end
    k = trial.trial_picks(first, g, t1, cf, ca, cg, cp, out)
    ks.set_fruit_in_flight(s, f0, 1 if old else 0)
    best = np.inf
    for i in range(k):
        best = min(best, cg[i])
    return best


@njit(cache=True)
def choose(s: KernelState, g: int, t: float, lookahead: int) -> tuple[int, int]:
    """The greedy decision ``(fruit, global arm)`` for group ``g`` waiting at ``t``; (-1, -1) if none.

    The state is left unchanged (all trials run on scratch copies).
    """
    out = np.zeros(core.out_size(ks.num_arms(s), ks.num_groups(s)))
    size = ks.num_fruits(s) * ks.num_arms(s)
    cf, ca = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
    cg, cp = np.empty(size), np.empty(size)
    k = trial.trial_picks(s, g, t, cf, ca, cg, cp, out)
    if k == 0:
        return -1, -1
    cf, ca, cg, cp = cf[:k], ca[:k], cg[:k], cp[:k]
    bf, ba = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
    bg, bp = np.empty(size), np.empty(size)
    order = np.argsort(cg, kind="mergesort")
    m = min(max(lookahead, 1), cf.shape[0])
    best_i, best_s, best_p = -1, np.inf, np.inf
    for r in range(m):
        i = order[r]
        sc = cg[i]
        if lookahead > 0:
            s2 = _follow_up(s, g, cf[i], ca[i], t, out, bf, ba, bg, bp)
            if s2 < np.inf:
                sc = s2
        if sc < best_s - TIE_S or (abs(sc - best_s) <= TIE_S and cp[i] < best_p - TIE_S):
            best_i, best_s, best_p = i, sc, cp[i]
    return cf[best_i], ca[best_i]


@njit(cache=True)
def greedy_queues(s0: KernelState, k_max: int, lookahead: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Run the greedy rule to the end from a state; returns ``(q_fruit, q_arm, q_len, makespan_s)``."""
    s = ks.copy_state(s0)
    num_groups = ks.num_groups(s)
    cap = ks.num_fruits(s) * 4 + 1
    qf = np.full((num_groups, cap), -1, dtype=np.int64)
    qa = np.full((num_groups, cap), -1, dtype=np.int64)
    ql = np.zeros(num_groups, dtype=np.int64)
    out = np.zeros(core.out_size(ks.num_arms(s), num_groups))
    while ks.steps(s) < k_max:
        g = core.next_decision(s)
        if g < 0:
            break
        t = ks.group_free_s(s, g)
        f, a = choose(s, g, t, lookahead)
        if f < 0 or ql[g] >= cap:
            ks.finish_group(s, g)
            continue
        core.commit(s, g, f, a, t, out)
        qf[g, ql[g]], qa[g, ql[g]] = f, a
        ql[g] += 1
    length = max(1, ql.max())
    return qf[:, :length].copy(), qa[:, :length].copy(), ql, ks.makespan_s(s)


def greedy_plan(state: PlanningState, lookahead: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The greedy plan from ``state`` in kernel form, with its simulated makespan."""
    return ks.call(greedy_queues, state.kernel, state.k_max, int(lookahead))


def greedy_portfolio(state: PlanningState, lookaheads: tuple[int, ...],
                     deadline_s: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The best greedy plan over several lookaheads (the first is always run; others until ``deadline_s``).

    The rule is myopic, so which lookahead wins varies from scene to scene by several percent
    (docs/benchmarks.md); trying a few is the cheapest start a search can have.
    ``deadline_s`` is a ``time.perf_counter()`` reading (None: run them all, deterministic).
    """
    plans = _greedy_plans(state, lookaheads, deadline_s)
    best = plans[0]
    for cand in plans[1:]:
        if cand[3] < best[3] - 1e-9:
            best = cand
    return best


def greedy_starts(state: PlanningState, lookaheads: tuple[int, ...], deadline_s: float | None = None,
                  keep: int = 1) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """The ``keep`` shortest distinct greedy plans over several lookaheads, shortest first.

    The lookaheads run as in :func:`greedy_portfolio`; plans whose makespans differ by at most
    1e-9 s count once (the earlier lookahead's is kept); ties keep the lookaheads' order.
    """
    distinct: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []
    for cand in _greedy_plans(state, lookaheads, deadline_s):
        if all(abs(cand[3] - p[3]) > 1e-9 for p in distinct):
            distinct.append(cand)
    return sorted(distinct, key=lambda p: p[3])[:max(1, int(keep))]


def _greedy_plans(state: PlanningState, lookaheads: tuple[int, ...],
                  deadline_s: float | None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """The greedy plan of each lookahead in order: the first always, the others until ``deadline_s``."""
    import time

    plans = [greedy_plan(state, lookaheads[0])]
    for la in lookaheads[1:]:
        if deadline_s is not None and time.perf_counter() >= deadline_s:
            break
        plans.append(greedy_plan(state, la))
    return plans


class GreedyPlanner(OnlinePlanner):
    """Online earliest-grasp-end rule with lookahead (see the module docstring).

    Args:
        lookahead: How many best first picks get a follow-up evaluation (0: pure earliest finish).
    """

    name = "greedy"
    warm_ups = (__name__,)

    def __init__(self, lookahead: int = 6) -> None:
        self.lookahead = int(lookahead)

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        g = sim.deciding_group
        pos = ks.kernel_array(public_scene.positions_m, np.float64)
        view = ks.replace_fields(sim.state, pos=pos, appear=ks.public_appear(sim.appear, sim.now_s))
        f, a = ks.call(choose, view, g, sim.now_s, self.lookahead)
        if f < 0:  # cannot happen while the group waits (it has work); fall back to any available choice
            f, a_local = np.argwhere(sim.available_mask())[0]
            return int(f), int(a_local)
        return int(f), int(a) - int(sim.grp_off[g])


class GreedyOfflinePlanner(StatePlanner):
    """The greedy rule run once on the public scene; its plan is then executed as a fixed plan."""

    name = "greedy-plan"
    warm_ups = (__name__,)

    def __init__(self, lookahead: int = 6) -> None:
        self.lookahead = int(lookahead)

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        qf, qa, ql, ms = greedy_plan(state, self.lookahead)
        return plan_from_arrays(qf, qa, ql), {"predicted_makespan_s": ms}


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile greedy's kernels and the planning state's (:mod:`harvestplan.planners.warmup`)."""
    state = PlanningState.from_scene(robot, scene)
    qf, qa, ql, _ = greedy_plan(state)
    state.makespan(qf, qa, ql)
    run_online(GreedyPlanner(), robot, scene)
