"""Simulator-in-the-loop local search: improve any plan within a time budget.

The search works on plans in kernel form (one queue of (fruit, arm) per group) and scores
every candidate with the simulator kernel (:func:`harvestplan.sim.core.run_plan_from`,
the same rule as :class:`harvestplan.sim.plan.FastPlanEvaluator`). Moves:

* **relocate** (remove and reinsert): one pick moves to a random position of any queue,
  with a random arm that can reach the fruit (between arms, between groups);
* **swap**: two picks exchange places (arms are kept when they reach the new fruit);
* **2-opt**: a segment of one queue is reversed;
* **arm change**: one pick moves to another arm of its group;
* **or-opt**: a segment of 1-3 picks moves elsewhere in its queue;
* **destroy and repair** (large neighbourhood): 2-4 picks close to a random one are
  removed and reinserted one by one, each at the best of a few sampled (arm, position)
  pairs.

Acceptance is simulated annealing with a temperature that falls linearly with the time
used, from ``t0_frac`` of the start makespan to zero; the best plan seen is returned.
Moves run in numba in batches; the time budget is checked between batches.

:class:`LNSPlanner` starts from the greedy plan; :class:`BestPlanner` (registry name
``best``) starts from the best of greedy, tao-ga and sim-ga and is the anytime best-known
reference used in experiments.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import njit

from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.sim.core import run_plan_from
from harvestplan.sim.plan import Plan
from harvestplan.sim.state import KernelState

NUM_MOVES = 6


@njit(cache=True)
def _entry(ql: np.ndarray, k: int) -> tuple[int, int]:
    """The ``k``-th pick over all queues as (group, index)."""
    for g in range(ql.shape[0]):
        if k < ql[g]:
            return g, k
        k -= ql[g]
    return -1, -1


@njit(cache=True)
def _remove(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, g: int, i: int) -> tuple[int, int]:
    f, a = qf[g, i], qa[g, i]
    for j in range(i, ql[g] - 1):
        qf[g, j], qa[g, j] = qf[g, j + 1], qa[g, j + 1]
    ql[g] -= 1
    return f, a


@njit(cache=True)
def _insert(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, g: int, i: int, f: int, a: int) -> None:
    for j in range(ql[g], i, -1):
        qf[g, j], qa[g, j] = qf[g, j - 1], qa[g, j - 1]
    qf[g, i], qa[g, i] = f, a
    ql[g] += 1


@njit(cache=True)
def _random_arm(f: int, arms: np.ndarray, count: np.ndarray) -> int:
    return arms[f, np.random.randint(count[f])]


@njit(cache=True)
def _arm_in_group(f: int, g: int, arms: np.ndarray, count: np.ndarray, arm_group: np.ndarray) -> int:
    """A random arm of group ``g`` that reaches ``f``; -1 when none does."""
    k = 0
    for j in range(count[f]):
        if arm_group[arms[f, j]] == g:
            k += 1
    if k == 0:
        return -1
    r = np.random.randint(k)
    for j in range(count[f]):
        if arm_group[arms[f, j]] == g:
            if r == 0:
                return arms[f, j]
            r -= 1
    return -1


@njit(cache=True)
def _swap(qf, qa, ql, arms, count, arm_group, reach) -> bool:  # noqa: ANN001
    total = ql.sum()
    g1, i1 = _entry(ql, np.random.randint(total))
    g2, i2 = _entry(ql, np.random.randint(total))
    f1, f2 = qf[g1, i1], qf[g2, i2]
    a1 = qa[g1, i1] if reach[f2, qa[g1, i1]] else _arm_in_group(f2, g1, arms, count, arm_group)
    a2 = qa[g2, i2] if reach[f1, qa[g2, i2]] else _arm_in_group(f1, g2, arms, count, arm_group)
    if a1 < 0 or a2 < 0 or f1 == f2:
        return False
    qf[g1, i1], qa[g1, i1] = f2, a1
    qf[g2, i2], qa[g2, i2] = f1, a2
    return True


@njit(cache=True)
def _two_opt(qf, qa, ql, or_opt: bool) -> bool:  # noqa: ANN001
    g = np.random.randint(ql.shape[0])
    if ql[g] < 2:
        return False
    i, j = np.random.randint(ql[g]), np.random.randint(ql[g])
    if i == j:
        return False
    if i > j:
        i, j = j, i
    if not or_opt:
        qf[g, i:j + 1] = qf[g, i:j + 1][::-1].copy()
        qa[g, i:j + 1] = qa[g, i:j + 1][::-1].copy()
        return True
    seg = min(1 + np.random.randint(3), ql[g] - i)
    sf, sa = qf[g, i:i + seg].copy(), qa[g, i:i + seg].copy()
    for _ in range(seg):
        _remove(qf, qa, ql, g, i)
    pos = np.random.randint(ql[g] + 1)
    for s in range(seg):
        _insert(qf, qa, ql, g, pos + s, sf[s], sa[s])
    return True


@njit(cache=True)
def _repair(qf, qa, ql, removed, num_removed, arms, count, arm_group, samples, s: KernelState,  # noqa: ANN001
            k_max: int) -> None:
    """Reinsert removed fruits one by one, each at the best of ``samples`` random (arm, position)."""
    for r in range(num_removed):
        f = removed[r]
        best, bg, bi, ba = np.inf, -1, -1, -1
        for _ in range(samples):
            a = _random_arm(f, arms, count)
            g = arm_group[a]
            i = np.random.randint(ql[g] + 1)
            _insert(qf, qa, ql, g, i, f, a)
            ms = run_plan_from(s, qf, qa, ql, k_max)
            _remove(qf, qa, ql, g, i)
            if ms < best:
                best, bg, bi, ba = ms, g, i, a
        _insert(qf, qa, ql, bg, bi, f, ba)


@njit(cache=True)
def _destroy_repair(qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int) -> bool:  # noqa: ANN001
    pos = s.pos
    total = ql.sum()
    k = min(2 + np.random.randint(3), total)
    g0, i0 = _entry(ql, np.random.randint(total))
    f0 = qf[g0, i0]
    fr = np.empty(total, dtype=np.int64)
    dist = np.empty(total)
    j = 0
    for g in range(ql.shape[0]):
        for i in range(ql[g]):
            f = qf[g, i]
            fr[j] = f
            dist[j] = abs(pos[f, 0] - pos[f0, 0]) + abs(pos[f, 2] - pos[f0, 2]) + 0.3 * np.random.random()
            j += 1
    removed = fr[np.argsort(dist)[:k]]
    for r in range(k):
        for g in range(ql.shape[0]):
            for i in range(ql[g]):
                if qf[g, i] == removed[r]:
                    _remove(qf, qa, ql, g, i)
                    break
    _repair(qf, qa, ql, removed, k, arms, count, arm_group, 6, s, k_max)
    return True


@njit(cache=True)
def _move(kind: int, qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int) -> bool:  # noqa: ANN001
    """Apply one random move of ``kind`` in place; False when it did nothing."""
    reach = s.reach
    total = ql.sum()
    if total == 0:
        return False
    if kind == 0 or kind == 3:
        g, i = _entry(ql, np.random.randint(total))
        f, a = qf[g, i], qa[g, i]
        if kind == 3:
            b = _arm_in_group(f, g, arms, count, arm_group)
            if b == a:
                return False
            qa[g, i] = b
            return True
        _remove(qf, qa, ql, g, i)
        b = _random_arm(f, arms, count)
        h = arm_group[b]
        _insert(qf, qa, ql, h, np.random.randint(ql[h] + 1), f, b)
        return True
    if kind == 1:
        return _swap(qf, qa, ql, arms, count, arm_group, reach)
    if kind == 2 or kind == 4:
        return _two_opt(qf, qa, ql, kind == 4)
    return _destroy_repair(qf, qa, ql, arms, count, arm_group, s, k_max)


@njit(cache=True)
def lns_batch(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group,  # noqa: ANN001
              s: KernelState, k_max: int) -> tuple[float, float]:
    """``num_moves`` annealing steps on the current plan (in place); updates the best plan in place."""
    np.random.seed(seed)
    for _ in range(num_moves):
        cf, ca, cl = qf.copy(), qa.copy(), ql.copy()
        if not _move(np.random.randint(6), cf, ca, cl, arms, count, arm_group, s, k_max):
            continue
        ms = run_plan_from(s, cf, ca, cl, k_max)
        if ms <= cur or (temp > 0 and np.random.random() < math.exp(-(ms - cur) / temp)):
            qf[:], qa[:], ql[:] = cf, ca, cl
            cur = ms
            if ms < best - 1e-9:
                bqf[:], bqa[:], bql[:] = cf, ca, cl
                best = ms
    return cur, best


def improve(state: PlanningState, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, rng: np.random.Generator,
            time_budget_s: float, *, t0_frac: float = 0.005, batch: int = 200,
            max_moves: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Improve a kernel-form plan for ``time_budget_s`` (or ``max_moves``); returns ``(qf, qa, ql, makespan, moves)``."""
    from harvestplan.planners.genetic import reach_table

    cap = int(ql.sum()) + 1
    g = len(ql)
    cq_f, cq_a = np.full((g, cap), -1, dtype=np.int64), np.full((g, cap), -1, dtype=np.int64)
    for h in range(g):
        cq_f[h, : ql[h]], cq_a[h, : ql[h]] = qf[h, : ql[h]], qa[h, : ql[h]]
    cq_l = np.array(ql, dtype=np.int64)
    arms, count = reach_table(state.reach, state.open_fruits())
    cur = state.makespan(cq_f, cq_a, cq_l)
    bqf, bqa, bql, best = cq_f.copy(), cq_a.copy(), cq_l.copy(), cur
    t0, moves, temp0 = time.perf_counter(), 0, t0_frac * cur
    while cq_l.sum() > 1:
        frac = (time.perf_counter() - t0) / time_budget_s if time_budget_s > 0 else 1.0
        if frac >= 1.0 or (max_moves is not None and moves >= max_moves):
            break
        seed = int(rng.integers(2**31 - 1))
        cur, best = lns_batch(cq_f, cq_a, cq_l, cur, bqf, bqa, bql, best, batch, temp0 * (1 - frac), seed,
                              arms, count, state.arm_group, state.kernel, int(state.k_max))
        moves += batch
    return bqf, bqa, bql, float(best), moves


class LNSPlanner(StatePlanner):
    """Greedy start + simulator-in-the-loop local search for ``time_budget_s`` (default ``budget_s``).

    Args:
        budget_s: Search time when the caller gives no budget.
    """

    name = "lns"

    def __init__(self, budget_s: float = 2.0) -> None:
        self.budget_s = float(budget_s)

    def start(self, state: PlanningState, rng: np.random.Generator,
              time_budget_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The starting plan (greedy)."""
        return greedy_plan(state)[:3]

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   time_budget_s: float | None) -> tuple[Plan, dict[str, Any]]:
        budget = self.budget_s if time_budget_s is None else float(time_budget_s)
        t0 = time.perf_counter()
        qf, qa, ql = self.start(state, rng, budget)
        start_ms = state.makespan(qf, qa, ql)
        left = max(0.0, budget - (time.perf_counter() - t0))
        qf, qa, ql, ms, moves = improve(state, qf, qa, ql, rng, left)
        return plan_from_arrays(qf, qa, ql), {"start_makespan_s": start_ms, "predicted_makespan_s": ms,
                                              "moves": moves}


class BestPlanner(LNSPlanner):
    """The anytime best-known reference: the best of greedy, tao-ga and sim-ga, then LNS.

    Args:
        budget_s: Total planning time when the caller gives no budget.
    """

    name = "best"

    def __init__(self, budget_s: float = 4.0) -> None:
        super().__init__(budget_s)

    def start(self, state: PlanningState, rng: np.random.Generator,
              time_budget_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from harvestplan.planners.sim_ga import SimGAPlanner
        from harvestplan.planners.tao_ga import TaoGAPlanner

        cands = [greedy_plan(state)[:3]]
        for planner, share in ((TaoGAPlanner(), 0.1), (SimGAPlanner(), 0.3)):
            plan, _ = planner.plan_state(state, rng, share * time_budget_s)
            cands.append(plan.to_arrays())
        return min(cands, key=lambda q: state.makespan(*q))
