"""The policy as the repair of an iterated local search: keep a plan's first decisions, resample the rest.

A **kick** takes the best plan found so far, replays its first ``k`` decisions (in the order the
simulator asks for them, ``k`` drawn uniformly from the plan's first ``cut_share`` of decisions)
on a trace-free simulator of the planning state, and completes the plan from there with
``batch`` rollouts of the policy sampled at a temperature: a destroy of the plan's tail and a
repair by the learned policy. The shortest completed plan is then polished by the local search
(:func:`harvestplan.planners.lns.improve`) and replaces the best plan when it is shorter.
:class:`harvestplan.learning.search_planner.PPOSearchPlanner` runs kicks after its local search
(its ``kicks`` option); every candidate is timed by the one simulator kernel.

With a ``window`` of W decisions the kick is local: the policy makes only the W decisions after
the cut, and the plan then goes on with the rest of its own queues (the fruits the prefix and the
window took removed), a destroy of W consecutive decisions repaired by the policy (session 10).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator

KernelPlan = tuple[np.ndarray, np.ndarray, np.ndarray]
Rollouts = Callable[[Simulator, np.ndarray, int | None], list[KernelPlan]]
Prefer = Callable[[Simulator, int, tuple[int, int]], None]


def replay_prefix(base: Simulator, plan: KernelPlan, num_decisions: int,
                  prefer: Prefer | None = None) -> tuple[Simulator, list[list[tuple[int, int]]]]:
    """A copy of ``base`` after the plan's first ``num_decisions`` decisions, and those decisions per group.

    Args:
        base: The simulator of the planning state (left unchanged).
        plan: ``(q_fruit [G, L], q_arm [G, L], q_len [G])``, kernel form, global arm ids.
        num_decisions: Decisions to replay; entries the simulator refuses (no longer available)
            are skipped as :func:`harvestplan.sim.plan.execute_plan` skips them.
        prefer: Called before each replayed decision with the simulator, the decision's index and the
            plan's ``(fruit, global arm)`` there (``prefer(sim, k, chosen)``), e.g. to ask the policy what
            it would choose instead.

    Returns:
        The simulator at the cut and the replayed entries ``[(fruit_id, arm_id), ...]`` per group.
    """
    qf, qa, ql = plan
    sim = base.copy(record_trace=False)
    off = sim.grp_off
    ptr = [0] * len(ql)
    kept: list[list[tuple[int, int]]] = [[] for _ in ql]
    made = 0
    while made < num_decisions and not sim.done:
        g = sim.deciding_group
        mask = sim.available_mask(g)
        chosen = None
        while ptr[g] < ql[g]:
            f, a = int(qf[g, ptr[g]]), int(qa[g, ptr[g]])
            ptr[g] += 1
            if mask[f, a - int(off[g])]:
                chosen = (f, a)
                break
        if chosen is None:
            break  # this group's queue is spent: the rest of the plan is the completion's
        if prefer is not None:
            prefer(sim, made, chosen)
        sim.decide(chosen[0], chosen[1] - int(off[g]))
        kept[g].append(chosen)
        made += 1
    return sim, kept


def disagreements(base: Simulator, plan: KernelPlan, choice: Callable[[Simulator], tuple[int, int]]) -> list[int]:
    """The indices of the plan's decisions (in the simulator's order) where ``choice`` (the policy's
    greedy decision, ``(fruit, global arm)``) differs from the plan's."""
    out: list[int] = []

    def check(sim: Simulator, k: int, chosen: tuple[int, int]) -> None:
        if choice(sim) != chosen:
            out.append(k)

    replay_prefix(base, plan, int(plan[2].sum()), check)
    return out


def _rest_of(plan: KernelPlan, used: set[int]) -> list[list[tuple[int, int]]]:
    """Each group's queue of ``plan`` without the fruits in ``used``, in the plan's order."""
    qf, qa, ql = plan
    return [[(int(qf[g, i]), int(qa[g, i])) for i in range(int(ql[g])) if int(qf[g, i]) not in used] for g in range(len(ql))]


def kick(base: Simulator, plan: KernelPlan, rollouts: Rollouts, pos: np.ndarray, rng: np.random.Generator,
         cut_share: float, makespan: Callable[[np.ndarray, np.ndarray, np.ndarray], float],
         window: int = 0, cuts: list[int] | None = None) -> tuple[float, KernelPlan]:
    """The shortest of the policy's completions of ``plan`` cut after a random prefix: ``(makespan, plan)``.

    Args:
        base: The simulator of the planning state.
        plan: The plan to cut (kernel form).
        rollouts: Continues a simulator with the policy: ``rollouts(sim, pos, max_steps)`` -> the suffix
            plans (``max_steps`` None: to the end of the run).
        pos: The fruit positions the policy observes ``[n, 3]``.
        rng: The search's generator (draws the cut).
        cut_share: The cut is drawn uniformly from the first ``cut_share`` of the plan's decisions.
        makespan: Times a kernel-form plan from the planning state (the simulator kernel).
        window: The policy's decisions after the cut; the plan's own queues follow them (0: the
            policy completes the plan).
        cuts: Decision indices to cut at (:func:`disagreements`), drawn uniformly from those in the
            plan's first ``cut_share``; None or none there: uniform over the first ``cut_share``.
    """
    total = int(plan[2].sum())
    limit = max(1, int(cut_share * total))
    early = [c for c in cuts or [] if c <= limit]
    k = int(early[int(rng.integers(0, len(early)))]) if early else int(rng.integers(0, limit + 1))
    sim, kept = replay_prefix(base, plan, k)
    best: tuple[float, KernelPlan] | None = None
    if sim.done:
        return makespan(*plan), plan
    for suffix in rollouts(sim, pos, window if window > 0 else None):
        sf, sa, sl = suffix
        queues = [kept[g] + [(int(sf[g, i]), int(sa[g, i])) for i in range(sl[g])] for g in range(len(kept))]
        if window > 0:
            rest = _rest_of(plan, {f for q in queues for f, _ in q})
            queues = [q + r for q, r in zip(queues, rest)]
        q = Plan.from_lists(queues).to_arrays()
        ms = makespan(*q)
        if best is None or ms < best[0]:
            best = (ms, q)
    assert best is not None
    return best
