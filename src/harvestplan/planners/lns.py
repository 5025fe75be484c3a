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
  pairs, half of them next to a near neighbour;
* **near relocate** and **near swap**: a pick moves next to, or swaps with, one of the 8
  fruits quickest to approach from its fruit (:func:`harvestplan.planners.queue_ops.near_table`);
  these keep large scenes improving, where a random position is almost always worse.

Acceptance is simulated annealing in cycles (:class:`LNSParams`): each cycle restarts from
the best plan seen with the temperature ``t0_frac`` of the start makespan, falling linearly
to zero over ``cycle`` iterations; the best plan seen is returned. Moves run in numba in
batches of ``batch`` (one iteration of the stopping rule); the rule is checked between
batches. Nothing reads the clock except a runtime stop, so with an iteration or evaluation
stop the same seed gives the same plan on any machine.

:class:`LNSPlanner` starts from the best greedy plan over three lookaheads;
:class:`BestPlanner` (registry name ``best``) starts from the best of greedy over eight
lookaheads, tao-ga and sim-ga and is the anytime best-known reference used in experiments.
Under a runtime stop the greedy starts get at most a quarter (lns) or half (best) of the time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.greedy import greedy_portfolio
from harvestplan.planners.queue_ops import (
    _arm_in_group,
    _entry,
    _insert,
    _random_arm,
    _remove,
    locate,
    near_relocate,
    near_swap,
    near_table,
)
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion, time_left_s
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.core import run_plan_from
from harvestplan.sim.plan import Plan
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import krandom, njit

NUM_MOVES = 8
REPAIR_SAMPLES = 6
LNS_LOOKAHEADS = (6, 3, 0)  # greedy starts of lns (the first is the greedy planner's own)
BEST_LOOKAHEADS = (6, 3, 0, 1, 2, 4, 9, 12)  # greedy starts of best


@njit(cache=True)
def _swap(qf, qa, ql, arms, count, arm_group, reach) -> bool:  # noqa: ANN001
    total = ql.sum()
    g1, i1 = _entry(ql, krandom.randint(total))
    g2, i2 = _entry(ql, krandom.randint(total))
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
    g = krandom.randint(ql.shape[0])
    if ql[g] < 2:
        return False
    i, j = krandom.randint(ql[g]), krandom.randint(ql[g])
    if i == j:
        return False
    if i > j:
        i, j = j, i
    if not or_opt:
        qf[g, i:j + 1] = qf[g, i:j + 1][::-1].copy()
        qa[g, i:j + 1] = qa[g, i:j + 1][::-1].copy()
        return True
    seg = min(1 + krandom.randint(3), ql[g] - i)
    sf, sa = qf[g, i:i + seg].copy(), qa[g, i:i + seg].copy()
    for _ in range(seg):
        _remove(qf, qa, ql, g, i)
    pos = krandom.randint(ql[g] + 1)
    for s in range(seg):
        _insert(qf, qa, ql, g, pos + s, sf[s], sa[s])
    return True


@njit(cache=True)
def _repair(qf, qa, ql, removed, num_removed, arms, count, arm_group, samples, s: KernelState, k_max: int,  # noqa: ANN001
            near) -> None:
    """Reinsert removed fruits one by one, each at the best of ``samples`` (arm, position) pairs.

    Half the samples are random; the other half sit next to a near neighbour of the fruit.
    """
    for r in range(num_removed):
        f = removed[r]
        best, bg, bi, ba = np.inf, -1, -1, -1
        for k in range(samples):
            a, g, i = -1, -1, -1
            if k % 2 == 1:
                f2 = near[f, krandom.randint(near.shape[1])]
                g, i = locate(qf, ql, f2) if f2 >= 0 else (-1, -1)
                a = _arm_in_group(f, g, arms, count, arm_group) if g >= 0 else -1
                i += krandom.randint(2)
            if a < 0:
                a = _random_arm(f, arms, count)
                g = arm_group[a]
                i = krandom.randint(ql[g] + 1)
            _insert(qf, qa, ql, g, i, f, a)
            ms = run_plan_from(s, qf, qa, ql, k_max)
            _remove(qf, qa, ql, g, i)
            if ms < best:
                best, bg, bi, ba = ms, g, i, a
        _insert(qf, qa, ql, bg, bi, f, ba)


@njit(cache=True)
def _destroy_repair(qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int, near) -> int:  # noqa: ANN001
    pos = s.pos
    total = ql.sum()
    k = min(2 + krandom.randint(3), total)
    g0, i0 = _entry(ql, krandom.randint(total))
    f0 = qf[g0, i0]
    fr = np.empty(total, dtype=np.int64)
    dist = np.empty(total)
    j = 0
    for g in range(ql.shape[0]):
        for i in range(ql[g]):
            f = qf[g, i]
            fr[j] = f
            dist[j] = abs(pos[f, 0] - pos[f0, 0]) + abs(pos[f, 2] - pos[f0, 2]) + 0.3 * krandom.random()
            j += 1
    removed = fr[np.argsort(dist, kind="mergesort")[:k]]  # stable: compiled and interpreted break ties alike
    for r in range(k):
        for g in range(ql.shape[0]):
            for i in range(ql[g]):
                if qf[g, i] == removed[r]:
                    _remove(qf, qa, ql, g, i)
                    break
    _repair(qf, qa, ql, removed, k, arms, count, arm_group, REPAIR_SAMPLES, s, k_max, near)
    return k * REPAIR_SAMPLES


@njit(cache=True)
def _move(kind: int, qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int, near) -> int:  # noqa: ANN001
    """Apply one random move of ``kind`` in place; -1 when it did nothing, else the evaluations it made."""
    reach = s.reach
    total = ql.sum()
    if total == 0:
        return -1
    if kind == 0 or kind == 3:
        g, i = _entry(ql, krandom.randint(total))
        f, a = qf[g, i], qa[g, i]
        if kind == 3:
            b = _arm_in_group(f, g, arms, count, arm_group)
            if b == a:
                return -1
            qa[g, i] = b
            return 0
        _remove(qf, qa, ql, g, i)
        b = _random_arm(f, arms, count)
        h = arm_group[b]
        _insert(qf, qa, ql, h, krandom.randint(ql[h] + 1), f, b)
        return 0
    if kind == 1:
        return 0 if _swap(qf, qa, ql, arms, count, arm_group, reach) else -1
    if kind == 2 or kind == 4:
        return 0 if _two_opt(qf, qa, ql, kind == 4) else -1
    if kind == 6:
        return 0 if near_relocate(qf, qa, ql, near, arms, count, arm_group) else -1
    if kind == 7:
        return 0 if near_swap(qf, qa, ql, near, reach) else -1
    return _destroy_repair(qf, qa, ql, arms, count, arm_group, s, k_max, near)


@njit(cache=True)
def lns_batch(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group,  # noqa: ANN001
              s: KernelState, k_max: int, near) -> tuple[float, float, int]:
    """``num_moves`` annealing steps on the current plan (in place); updates the best plan in place.

    Returns ``(current makespan, best makespan, kernel evaluations made)``.
    """
    krandom.seed(seed)
    evals = 0
    for _ in range(num_moves):
        cf, ca, cl = qf.copy(), qa.copy(), ql.copy()
        inner = _move(krandom.randint(NUM_MOVES), cf, ca, cl, arms, count, arm_group, s, k_max, near)
        if inner < 0:
            continue
        ms = run_plan_from(s, cf, ca, cl, k_max)
        evals += inner + 1
        if ms <= cur or (temp > 0 and krandom.random() < math.exp(-(ms - cur) / temp)):
            qf[:], qa[:], ql[:] = cf, ca, cl
            cur = ms
            if ms < best - 1e-9:
                bqf[:], bqa[:], bql[:] = cf, ca, cl
                best = ms
    return cur, best, evals


@dataclass(frozen=True)
class LNSParams:
    """Parameters of the annealing schedule of :func:`improve`.

    Attributes:
        t0_frac: Start temperature as a share of the start makespan.
        batch: Moves per iteration (the unit a stopping rule's iteration counts).
        cycle: Iterations per annealing cycle; each cycle restarts from the best plan with the
            start temperature, which falls linearly to zero over the cycle (restarts keep a
            long search improving; the schedule does not read the clock, so it is deterministic).
        descent_patience: Before the cycles, batches at temperature 0 (pure descent) run until
            this many in a row have not lowered the best makespan (0: anneal from the start).
            On large scenes a hot start wanders off for the whole default budget; descent
            first gets the easy gains (docs/benchmarks.md, issue 10).
    """

    t0_frac: float = 0.005
    batch: int = 100
    cycle: int = 100
    descent_patience: int = 3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t0_frac) and self.t0_frac >= 0):
            raise HarvestPlanError(f"t0_frac must be a finite number >= 0, got {self.t0_frac!r}")
        if self.batch < 1 or self.cycle < 1:
            raise HarvestPlanError("batch and cycle must be >= 1")
        if self.descent_patience < 0:
            raise HarvestPlanError(f"descent_patience must be >= 0, got {self.descent_patience!r}")


def improve(state: PlanningState, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, rng: np.random.Generator,
            stop: StoppingCriterion, params: LNSParams | None = None, *,
            batch: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """Improve a kernel-form plan until ``stop`` (one iteration = one batch of moves).

    Returns ``(qf, qa, ql, makespan, moves)``.
    """
    from harvestplan.planners.genetic import reach_table

    p = params or LNSParams()
    size = p.batch if batch is None else int(batch)
    cap = int(ql.sum()) + 1
    g = len(ql)
    cq_f, cq_a = np.full((g, cap), -1, dtype=np.int64), np.full((g, cap), -1, dtype=np.int64)
    for h in range(g):
        cq_f[h, : ql[h]], cq_a[h, : ql[h]] = qf[h, : ql[h]], qa[h, : ql[h]]
    cq_l = np.array(ql, dtype=np.int64)
    fruits = state.open_fruits()
    arms, count = reach_table(state.reach, fruits)
    vx, _vy, vz = ks.speeds_mps(state.rp)
    near = near_table(state.pos, fruits, (float(vx), float(vz)))
    cur = state.makespan(cq_f, cq_a, cq_l)
    bqf, bqa, bql, best = cq_f.copy(), cq_a.copy(), cq_l.copy(), cur
    it, evals, temp0 = 0, 1, p.t0_frac * cur
    descent, phase, idle = p.descent_patience > 0, 0, 0
    while cq_l.sum() > 1 and not stop(best, evals):
        if not descent and phase % p.cycle == 0 and phase > 0:  # restart the cycle from the best plan
            cq_f[:], cq_a[:], cq_l[:], cur = bqf, bqa, bql, best
        seed = int(rng.integers(2**31 - 1))
        before = best
        temp = 0.0 if descent else temp0 * (1.0 - (phase % p.cycle) / p.cycle)
        cur, best, evals = lns_batch(cq_f, cq_a, cq_l, cur, bqf, bqa, bql, best, size, temp, seed, arms, count,
                                     state.arm_group, state.kernel, int(state.k_max), near)
        it += 1
        if descent:  # descend until descent_patience batches in a row gain nothing; then anneal in cycles
            idle = 0 if best < before - 1e-9 else idle + 1
            descent = idle < p.descent_patience
        else:
            phase += 1
    return bqf, bqa, bql, float(best), it * size


def within(stop: StoppingCriterion, budget_s: float | None) -> StoppingCriterion:
    """``stop``, also ending ``budget_s`` seconds from now (None: ``stop`` alone)."""
    return stop if budget_s is None else MultipleCriteria([stop, MaxRuntime(max(0.0, budget_s))])


class LNSPlanner(StatePlanner):
    """Greedy start + simulator-in-the-loop local search (one ``stop`` iteration: a batch of moves).

    Args:
        time_limit_s: Search time when the caller gives no ``stop`` (``MaxRuntime``).
        t0_frac, batch, cycle: The annealing schedule (:class:`LNSParams`).
    """

    name = "lns"
    warm_ups: tuple[str, ...] | None = (__name__, "harvestplan.planners.greedy")  # its start is greedy's

    def __init__(self, time_limit_s: float = 2.0, t0_frac: float = 0.005, batch: int = 100, cycle: int = 100) -> None:
        self.time_limit_s = float(MaxRuntime(time_limit_s).max_runtime_s)
        self.params = LNSParams(float(t0_frac), int(batch), int(cycle))

    def default_stop(self) -> StoppingCriterion:
        """The stop used when the caller gives none."""
        return MaxRuntime(self.time_limit_s)

    def start(self, state: PlanningState, rng: np.random.Generator,
              stop: StoppingCriterion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The starting plan: the best greedy plan over a few lookaheads (a runtime stop may cut the list)."""
        budget = time_left_s(stop)
        deadline = None if budget is None else time.perf_counter() + 0.25 * budget
        return greedy_portfolio(state, LNS_LOOKAHEADS, deadline)[:3]

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        stop = self.default_stop() if stop is None else stop
        budget = time_left_s(stop)
        t0 = time.perf_counter()
        qf, qa, ql = self.start(state, rng, stop)
        start_ms = state.makespan(qf, qa, ql)
        left = None if budget is None else budget - (time.perf_counter() - t0)
        qf, qa, ql, ms, moves = improve(state, qf, qa, ql, rng, within(stop, left), self.params)
        return plan_from_arrays(qf, qa, ql), {"start_makespan_s": start_ms, "predicted_makespan_s": ms,
                                              "moves": moves}


class BestPlanner(LNSPlanner):
    """The anytime best-known reference: the best of greedy, tao-ga and sim-ga, then LNS.

    The greedy starts (eight lookaheads) get at most half of a runtime stop; the GA starts
    run for at most ``ga_generations`` generations each (and 5 % and 15 % of a runtime stop); ``stop`` then bounds the LNS (its iterations are LNS
    batches), and a runtime term bounds the whole call.

    Args:
        time_limit_s: Total planning time when the caller gives no ``stop``.
        ga_generations: Generation cap of each GA start.
    """

    name = "best"
    warm_ups = None  # greedy, both GAs and the LNS

    def __init__(self, time_limit_s: float = 4.0, ga_generations: int = 100, **lns: Any) -> None:
        super().__init__(time_limit_s, **lns)
        self.ga_generations = int(ga_generations)

    def start(self, state: PlanningState, rng: np.random.Generator,
              stop: StoppingCriterion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from harvestplan.planners.sim_ga import SimGAPlanner
        from harvestplan.planners.tao_ga import TaoGAPlanner

        budget = time_left_s(stop)
        deadline = None if budget is None else time.perf_counter() + 0.5 * budget
        cands = [greedy_portfolio(state, BEST_LOOKAHEADS, deadline)[:3]]
        for planner, share in ((TaoGAPlanner(iterations=self.ga_generations), 0.05),
                               (SimGAPlanner(iterations=self.ga_generations), 0.15)):
            sub = MaxIterations(self.ga_generations) if budget is None else MaxRuntime(share * budget)
            plan, _ = planner.plan_state(state, rng, sub)
            cands.append(plan.to_arrays())
        return min(cands, key=lambda q: state.makespan(*q))


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile the local search's kernels (:mod:`harvestplan.planners.warmup`)."""
    state = PlanningState.from_scene(robot, scene)
    qf, qa, ql, _ = greedy_portfolio(state, (6,))
    improve(state, qf, qa, ql, np.random.default_rng(0), MaxIterations(1), batch=8)
