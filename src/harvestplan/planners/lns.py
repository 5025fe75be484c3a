"""Simulator-in-the-loop local search: improve any plan within a time budget.

The search works on plans in kernel form (one queue of (fruit, arm) per group) and scores
every candidate with the simulator kernel (:func:`harvestplan.sim.plan_run.run_plan_resume`: the
same rule as :class:`harvestplan.sim.plan.FastPlanEvaluator`, simulated only from the first
changed decision, from a snapshot of the current plan's run). The moves (relocate, swap,
2-opt, arm change, or-opt, destroy and repair, near relocate, near swap, and on large scenes the
time-aligned transfer and swap between groups) are in
:mod:`harvestplan.planners.lns_moves`; each is drawn with an adaptive weight (ALNS): its prior
(:data:`harvestplan.planners.lns_moves.MOVE_PRIOR`) times its recent makespan gain per
evaluation, with a floor (:class:`LNSParams`).

Acceptance is simulated annealing in cycles (:class:`LNSParams`): each cycle restarts from
the best plan seen with the temperature ``t0_frac`` of the start makespan, falling linearly
to zero over ``cycle`` iterations; the best plan seen is returned. Moves run in numba in
batches of ``batch`` (one iteration of the stopping rule); the rule is checked between
batches. Nothing reads the clock except a runtime stop, so with an iteration or evaluation
stop the same seed gives the same plan on any machine.

:class:`LNSPlanner` starts from the best greedy plan over three lookaheads (under a runtime
stop they get at most a quarter of the time); ``best``
(:class:`harvestplan.planners.best.BestPlanner`) races several starts with this search. The move
kinds' weights are in :mod:`harvestplan.planners.move_weights`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.greedy import greedy_portfolio
from harvestplan.planners.lns_moves import MOVE_PRIOR, NUM_MOVES, draw, move, score
from harvestplan.planners.move_weights import adapt, scene_prior
from harvestplan.planners.queue_ops import near_table
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import MaxIterations, MaxRuntime, MultipleCriteria, StoppingCriterion, time_left_s
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.checkpoints import adopt, borrowed_checkpoints, new_checkpoints, no_record
from harvestplan.sim.plan import Plan
from harvestplan.sim.plan_run import run_plan_resume_in, work_store
from harvestplan.sim.state import KernelState, borrowed_state
from harvestplan.util.jit import borrow, krandom, njit

CHECKPOINTS = 32  # snapshots of the current plan's run per evaluation (planning-time memory: 32 states)
LNS_LOOKAHEADS = (6, 3, 0)  # greedy starts of lns (the first is the greedy planner's own)


@njit(cache=True)
def lns_batch(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group,  # noqa: ANN001
              s: KernelState, k_max: int, near, ck, rec, weights, stats) -> tuple[float, float, int]:
    """``num_moves`` annealing steps on the current plan (in place); updates the best plan in place.

    ``ck`` and ``rec`` (:class:`harvestplan.sim.checkpoints.PlanCheckpoints`): the current plan's
    snapshots and a store for a candidate's; each candidate is simulated from its first change
    (:func:`harvestplan.planners.lns_moves.score`), which gives the makespan of a full run. Returns ``(current makespan, best
    makespan, kernel evaluations made)``. ``weights [NUM_MOVES]``: how often each move kind is drawn
    (relative); ``stats [NUM_MOVES, 2]`` gets, per kind, the evaluations spent and the makespan
    it took off the current plan.
    """
    return _batch_views(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group, s, k_max,
                        near, ck, rec, weights, stats, qf.copy(), qa.copy(), ql.copy(), work_store(s))


@njit(cache=True)
def _batch_views(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group,  # noqa: ANN001
                 s: KernelState, k_max: int, near, ck, rec, weights, stats, cf, ca, cl,  # noqa: ANN001
                 work) -> tuple[float, float, int]:  # noqa: ANN001
    """:func:`_batch_loop` on borrowed views of every array (:func:`harvestplan.util.jit.borrow`).

    ``cf, ca, cl`` (the candidate) and ``work`` (the runs' state) are scratch: temporaries of
    the caller's call, so, like the arguments, they outlive this one. Numba then counts no
    reference of any array of the batch (docs/benchmarks.md, issue 10, session 10).
    """
    b = borrow
    return _batch_loop(b(qf), b(qa), b(ql), cur, b(bqf), b(bqa), b(bql), best, num_moves, temp, seed, b(arms),
                       b(count), b(arm_group), borrowed_state(s), k_max, b(near), borrowed_checkpoints(ck),
                       borrowed_checkpoints(rec), b(weights), b(stats), b(cf), b(ca), b(cl),
                       borrowed_checkpoints(work))


@njit(cache=True)
def _batch_loop(qf, qa, ql, cur, bqf, bqa, bql, best, num_moves, temp, seed, arms, count, arm_group,  # noqa: ANN001
                s: KernelState, k_max: int, near, ck, rec, weights, stats, cf, ca, cl,  # noqa: ANN001
                work) -> tuple[float, float, int]:  # noqa: ANN001
    """The moves of :func:`lns_batch` (its arguments; ``cf, ca, cl``: the candidate, ``work``: the runs' state)."""
    krandom.seed(seed)
    evals = 0
    run_plan_resume_in(s, ck, -1, ck, qf, qa, ql, k_max, work)  # the current plan's snapshots
    scratch = no_record(s)
    base = (qf, qa, ql, ck)
    for _ in range(num_moves):
        cf[:, :], ca[:, :], cl[:] = qf, qa, ql
        kind = draw(weights)
        inner = move(kind, cf, ca, cl, arms, count, arm_group, s, k_max, near, base, scratch, work)
        if inner < 0:
            continue
        ms, c = score(s, k_max, base, cf, ca, cl, rec, work)
        evals += inner + 1
        stats[kind, 0] += inner + 1
        stats[kind, 1] += max(0.0, cur - ms)
        if ms <= cur or (temp > 0 and krandom.random() < math.exp(-(ms - cur) / temp)):
            qf[:], qa[:], ql[:] = cf, ca, cl
            adopt(ck, rec, c)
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
        descent_patience_per_fruit: The patience is at least this many batches per fruit of the
            plan (0.1: 10 batches at 100 fruits): on large scenes improving moves are rarer, and
            3 idle batches ended the descent long before it was done (docs/benchmarks.md).
        move_weights: Prior weight of each move kind (the order of :func:`harvestplan.planners.lns_moves.move`'s kinds).
        adapt_decay, adapt_floor: Adaptive move weights (:func:`harvestplan.planners.move_weights.adapt`; ``adapt_decay = 0``:
            the prior weights throughout).
        resume: Simulate each candidate only from its first changed decision, from a snapshot of
            the current plan's run (:mod:`harvestplan.sim.checkpoints`); the makespans, hence the
            search, are the same as without, only cheaper (False: every run from the start).
        aligned_min_fruits: The time-aligned moves between groups
            (:mod:`harvestplan.planners.aligned_moves`) are drawn only on plans of at least this
            many picks, with their prior scaled by the share of open fruits more than one group
            reaches (:func:`harvestplan.planners.move_weights.scene_prior`). On the 100-200-fruit tuning scenes of the overlap
            family they gained 0.2-0.7 %; smaller scenes were not measured enough to change
            their search (and the demo's plans) (docs/benchmarks.md, issue 10, session 7).
        near_k, near_k_large: How many near neighbours of each fruit the near moves and the repair
            choose from (:func:`harvestplan.planners.queue_ops.near_table`): ``near_k`` on plans of
            fewer than ``aligned_min_fruits`` picks, ``near_k_large`` on larger ones. 16 instead of 8
            gained 0.2-0.4 % on the 100- and 200-fruit overlap tuning scenes at equal iterations
            (docs/benchmarks.md, issue 10, session 8); small scenes (the demo) keep 8.
    """

    t0_frac: float = 0.005
    batch: int = 100
    cycle: int = 100
    descent_patience: int = 3
    descent_patience_per_fruit: float = 0.1
    resume: bool = True
    move_weights: tuple[float, ...] = MOVE_PRIOR
    adapt_decay: float = 0.9
    adapt_floor: float = 0.1
    aligned_min_fruits: int = 61
    near_k: int = 8
    near_k_large: int = 16

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t0_frac) and self.t0_frac >= 0):
            raise HarvestPlanError(f"t0_frac must be a finite number >= 0, got {self.t0_frac!r}")
        if self.batch < 1 or self.cycle < 1:
            raise HarvestPlanError("batch and cycle must be >= 1")
        if self.near_k < 1 or self.near_k_large < 1:
            raise HarvestPlanError(f"near_k and near_k_large must be >= 1, got {self.near_k!r}, {self.near_k_large!r}")
        if self.aligned_min_fruits < 0:
            raise HarvestPlanError(f"aligned_min_fruits must be >= 0, got {self.aligned_min_fruits!r}")
        if self.descent_patience < 0 or not self.descent_patience_per_fruit >= 0:
            raise HarvestPlanError("descent_patience and descent_patience_per_fruit must be >= 0, got "
                                   f"{self.descent_patience!r}, {self.descent_patience_per_fruit!r}")
        if len(self.move_weights) != NUM_MOVES or not all(w >= 0 for w in self.move_weights) \
                or sum(self.move_weights) <= 0:
            raise HarvestPlanError(f"move_weights must be {NUM_MOVES} numbers >= 0, not all 0, got {self.move_weights!r}")
        if not (0.0 <= self.adapt_decay < 1.0 and 0.0 < self.adapt_floor <= 1.0):
            raise HarvestPlanError("adapt_decay must be in [0, 1) and adapt_floor in (0, 1], got "
                                   f"{self.adapt_decay!r}, {self.adapt_floor!r}")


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
    near_k = p.near_k_large if int(ql.sum()) >= p.aligned_min_fruits else p.near_k
    near = near_table(state.pos, fruits, (float(vx), float(vz)), near_k)
    cur = state.makespan(cq_f, cq_a, cq_l)
    bqf, bqa, bql, best = cq_f.copy(), cq_a.copy(), cq_l.copy(), cur
    ck, rec = _checkpoint_stores(state, cap, p.resume)
    prior = scene_prior(p, state, fruits, int(ql.sum()))
    weights = prior.copy()
    stats, score = np.zeros((NUM_MOVES, 2)), np.zeros((NUM_MOVES, 2))
    it, evals, temp0 = 0, 1, p.t0_frac * cur
    descent, phase, idle = p.descent_patience > 0, 0, 0
    patience = max(p.descent_patience, math.ceil(p.descent_patience_per_fruit * int(ql.sum())))
    while cq_l.sum() > 1 and not stop(best, evals):
        if not descent and phase % p.cycle == 0 and phase > 0:  # restart the cycle from the best plan
            cq_f[:], cq_a[:], cq_l[:], cur = bqf, bqa, bql, best
        seed = int(rng.integers(2**31 - 1))
        before = best
        temp = 0.0 if descent else temp0 * (1.0 - (phase % p.cycle) / p.cycle)
        cur, best, evals = lns_batch(cq_f, cq_a, cq_l, cur, bqf, bqa, bql, best, size, temp, seed, arms, count,
                                     state.arm_group, state.kernel, int(state.k_max), near, ck, rec,
                                     weights, stats)
        it += 1
        if p.adapt_decay > 0:
            weights = adapt(p, score, stats, prior)
        if descent:  # descend until descent_patience batches in a row gain nothing; then anneal in cycles
            idle = 0 if best < before - 1e-9 else idle + 1
            descent = idle < patience
        else:
            phase += 1
    return bqf, bqa, bql, float(best), it * size


def _checkpoint_stores(state: PlanningState, num_entries: int, resume: bool) -> tuple[Any, Any]:
    """The current plan's snapshot store and a candidate's (about 32 snapshots a run).

    Without ``resume`` the snapshots are still recorded (the time-aligned moves read them as the
    current plan's timeline, :mod:`harvestplan.planners.aligned_moves`), but no run resumes from them.
    """
    steps = num_entries + state.num_groups + 2  # a fixed plan's run makes at most this many loop steps
    every = max(1, steps // CHECKPOINTS)
    slots = steps // every + 2
    return new_checkpoints(state.kernel, slots, every, resume), new_checkpoints(state.kernel, slots, every, resume)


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


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile the local search's kernels (:mod:`harvestplan.planners.warmup`)."""
    state = PlanningState.from_scene(robot, scene)
    qf, qa, ql, _ = greedy_portfolio(state, (6,))
    improve(state, qf, qa, ql, np.random.default_rng(0), MaxIterations(1), batch=8)
