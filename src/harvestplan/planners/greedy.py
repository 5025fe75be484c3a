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

The same rule is an online planner (:class:`GreedyPlanner`, deciding on the live simulator)
and a whole-plan constructor (:func:`greedy_queues`, used to start searches and to replan).
Everything runs in numba; a 50-fruit plan takes a few milliseconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from harvestplan.planners.base import OnlinePlanner
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator

TIE_S = 1e-3


@njit(cache=True)
def _try(g: int, f: int, a: int, t: float, rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray,
         grp_i: np.ndarray, fruit_i: np.ndarray, misc: np.ndarray, pos: np.ndarray, grp_off: np.ndarray,
         s_arm: np.ndarray, s_grp: np.ndarray, s_gi: np.ndarray, s_misc: np.ndarray, out: np.ndarray) -> None:
    """Commit (f, a) on the scratch arrays ``s_*`` (copied from the state first); ``fruit_i`` is left as it was."""
    s_arm[:] = arm_f
    s_grp[:] = grp_f
    s_gi[:] = grp_i
    s_misc[:] = misc
    old = fruit_i[f, core.FI_INFLIGHT]
    core.commit(g, f, a, t, rp, s_arm, s_grp, s_gi, fruit_i, pos, grp_off, s_misc, out)
    fruit_i[f, core.FI_INFLIGHT] = old


@njit(cache=True)
def _first_level(g: int, t: float, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach, grp_off,
                 out) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # noqa: ANN001
    """Every available (fruit, arm) of group ``g`` with its grasp end and placement end."""
    num_arms = reach.shape[1]
    n = fruit_i.shape[0]
    cf = np.empty(n * num_arms, dtype=np.int64)
    ca = np.empty(n * num_arms, dtype=np.int64)
    cg = np.empty(n * num_arms)
    cp = np.empty(n * num_arms)
    s_arm, s_grp, s_gi, s_misc = arm_f.copy(), grp_f.copy(), grp_i.copy(), misc.copy()
    k = 0
    for f in range(n):
        if not core.is_available(f, t, fruit_i, appear, num_arms):
            continue
        for a in range(grp_off[g], grp_off[g + 1]):
            if reach[f, a]:
                _try(g, f, a, t, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, s_arm, s_grp, s_gi, s_misc, out)
                cf[k], ca[k], cg[k], cp[k] = f, a, out[core.OUT_GRASP_END], out[core.OUT_PLACE_END]
                k += 1
    return cf[:k], ca[:k], cg[:k], cp[:k]


@njit(cache=True)
def _follow_up(g: int, f0: int, a0: int, t: float, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach,
               grp_off, out) -> float:  # noqa: ANN001
    """Grasp end of the best next pick of group ``g`` after committing (f0, a0); inf when none."""
    s_arm, s_grp, s_gi, s_misc = arm_f.copy(), grp_f.copy(), grp_i.copy(), misc.copy()
    _try(g, f0, a0, t, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, s_arm, s_grp, s_gi, s_misc, out)
    t1 = out[core.OUT_GRASP_END]
    s_gi[g, core.GI_FRUIT] = -1  # the first pick's outcome is known at its grasp end
    old = fruit_i[f0, core.FI_INFLIGHT]
    fruit_i[f0, core.FI_INFLIGHT] = 1  # not a candidate for the follow-up
    b_arm, b_grp, b_gi, b_misc = s_arm.copy(), s_grp.copy(), s_gi.copy(), s_misc.copy()
    best = np.inf
    num_arms = reach.shape[1]
    for f in range(fruit_i.shape[0]):
        if not core.is_available(f, t1, fruit_i, appear, num_arms):
            continue
        for a in range(grp_off[g], grp_off[g + 1]):
            if reach[f, a]:
                _try(g, f, a, t1, rp, s_arm, s_grp, s_gi, fruit_i, s_misc, pos, grp_off, b_arm, b_grp, b_gi, b_misc, out)
                best = min(best, out[core.OUT_GRASP_END])
    fruit_i[f0, core.FI_INFLIGHT] = old
    return best


@njit(cache=True)
def choose(g: int, t: float, rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray,
           fruit_i: np.ndarray, misc: np.ndarray, pos: np.ndarray, appear: np.ndarray, reach: np.ndarray,
           grp_off: np.ndarray, lookahead: int) -> tuple[int, int]:
    """The greedy decision ``(fruit, global arm)`` for group ``g`` waiting at ``t``; (-1, -1) if none.

    The state arrays are left unchanged (all trials run on scratch copies).
    """
    out = np.zeros(core.OUT_PUSH0 + core.PUSH_STRIDE * (reach.shape[1] + grp_f.shape[0]))
    cf, ca, cg, cp = _first_level(g, t, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach, grp_off, out)
    if cf.shape[0] == 0:
        return -1, -1
    order = np.argsort(cg, kind="mergesort")
    m = min(max(lookahead, 1), cf.shape[0])
    best_i, best_s, best_p = -1, np.inf, np.inf
    for r in range(m):
        i = order[r]
        s = cg[i]
        if lookahead > 0:
            s2 = _follow_up(g, cf[i], ca[i], t, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach,
                            grp_off, out)
            if s2 < np.inf:
                s = s2
        if s < best_s - TIE_S or (abs(s - best_s) <= TIE_S and cp[i] < best_p - TIE_S):
            best_i, best_s, best_p = i, s, cp[i]
    return cf[best_i], ca[best_i]


@njit(cache=True)
def greedy_queues(rp: np.ndarray, arm_f0: np.ndarray, grp_f0: np.ndarray, grp_i0: np.ndarray,
                  fruit_i0: np.ndarray, misc0: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray,
                  appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, k_max: int,
                  lookahead: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Run the greedy rule to the end from a state; returns ``(q_fruit, q_arm, q_len, makespan_s)``."""
    arm_f, grp_f, grp_i, fruit_i, misc = arm_f0.copy(), grp_f0.copy(), grp_i0.copy(), fruit_i0.copy(), misc0.copy()
    num_groups = grp_f.shape[0]
    cap = fruit_i.shape[0] * 4 + 1
    qf = np.full((num_groups, cap), -1, dtype=np.int64)
    qa = np.full((num_groups, cap), -1, dtype=np.int64)
    ql = np.zeros(num_groups, dtype=np.int64)
    out = np.zeros(core.OUT_PUSH0 + core.PUSH_STRIDE * (reach.shape[1] + num_groups))
    while misc[core.MI_STEPS] < k_max:
        g = core.next_decision(grp_f, grp_i, fruit_i, need, drop, appear, reach, grp_off)
        if g < 0:
            break
        t = grp_f[g, core.GF_FREE]
        f, a = choose(g, t, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach, grp_off, lookahead)
        if f < 0 or ql[g] >= cap:
            grp_i[g, core.GI_DONE] = 1
            continue
        core.commit(g, f, a, t, rp, arm_f, grp_f, grp_i, fruit_i, pos, grp_off, misc, out)
        qf[g, ql[g]], qa[g, ql[g]] = f, a
        ql[g] += 1
    length = max(1, ql.max())
    return qf[:, :length].copy(), qa[:, :length].copy(), ql, misc[core.MI_MAKESPAN]


def greedy_plan(state: PlanningState, lookahead: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The greedy plan from ``state`` in kernel form, with its simulated makespan."""
    s = state
    return greedy_queues(s.rp, s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc, s.pos, s.need, s.drop, s.appear,
                         s.reach, s.grp_off, s.k_max, int(lookahead))


def greedy_portfolio(state: PlanningState, lookaheads: tuple[int, ...],
                     deadline_s: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The best greedy plan over several lookaheads (the first is always run; others until ``deadline_s``).

    The rule is myopic, so which lookahead wins varies from scene to scene by several percent
    (docs/benchmarks.md); trying a few is the cheapest start a search can have.
    ``deadline_s`` is a ``time.perf_counter()`` reading (None: run them all, deterministic).
    """
    import time

    best = greedy_plan(state, lookaheads[0])
    for la in lookaheads[1:]:
        if deadline_s is not None and time.perf_counter() >= deadline_s:
            break
        cand = greedy_plan(state, la)
        if cand[3] < best[3] - 1e-9:
            best = cand
    return best


class GreedyPlanner(OnlinePlanner):
    """Online earliest-grasp-end rule with lookahead (see the module docstring).

    Args:
        lookahead: How many best first picks get a follow-up evaluation (0: pure earliest finish).
    """

    name = "greedy"

    def __init__(self, lookahead: int = 6) -> None:
        self.lookahead = int(lookahead)

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        g = sim.deciding_group
        pos = np.ascontiguousarray(public_scene.positions_m, dtype=np.float64)
        appear = np.where(sim.appear <= sim.now_s + core.EPS, 0.0, np.inf)
        f, a = choose(g, sim.now_s, sim.rp, sim.arm_f, sim.grp_f, sim.grp_i, sim.fruit_i, sim.misc, pos, appear,
                      sim.reach, sim.grp_off, self.lookahead)
        if f < 0:  # cannot happen while the group waits (it has work); fall back to any available choice
            f, a_local = np.argwhere(sim.available_mask())[0]
            return int(f), int(a_local)
        return int(f), int(a) - int(sim.grp_off[g])


class GreedyOfflinePlanner(StatePlanner):
    """The greedy rule run once on the public scene; its plan is then executed as a fixed plan."""

    name = "greedy-plan"

    def __init__(self, lookahead: int = 6) -> None:
        self.lookahead = int(lookahead)

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        qf, qa, ql, ms = greedy_plan(state, self.lookahead)
        return plan_from_arrays(qf, qa, ql), {"predicted_makespan_s": ms}

