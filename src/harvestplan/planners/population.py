"""A population of LNS-educated plans with band crossover, as PyVRP's HGS does it, on our plan form.

:func:`population_search` keeps up to ``size`` distinct plans (kernel form: one queue of
(fruit, arm) per group). Each start is educated by the local search of
:func:`harvestplan.planners.lns.improve`; then, until the stop, two parents drawn by a binary
tournament on makespan make a child by :func:`crossover`, the child is educated the same way, and
joins unless a member has its makespan (the longest member leaves beyond ``size``).

:func:`crossover` is an SREX/OX-like exchange of queues: a random band of the row along x or z
keeps parent A's picks (group and arm) for the fruits inside it and parent B's for the others;
each group's queue merges its kept picks by their relative position in their parent's queue.

Every education runs under one phase of the caller's stop (:class:`Phase`): a phase ends after its
own number of iterations without passing that check on, so the caller's rule counts exactly the
iterations that ran. With an iteration or evaluation stop the same seed gives the same plan on any
machine. At 100 fruits, 12000 iterations of it gave plans 1.2-1.5 % shorter than ``best``'s on the
tuning scenes and 0.3-6.7 % on the held-out ones (docs/benchmarks.md, issue 10, session 10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.lns import LNSParams, improve
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.stop.spec import evaluations_left, iterations_left, time_left_s

Queues = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PopulationParams:
    """Parameters of :func:`population_search`.

    Attributes:
        size: Plans kept (the population's size).
        start_iters: LNS iterations that educate each start.
        child_iters: LNS iterations that educate each child.
    """

    size: int = 8
    start_iters: int = 300
    child_iters: int = 150

    def __post_init__(self) -> None:
        if self.size < 2 or self.start_iters < 1 or self.child_iters < 1:
            raise HarvestPlanError(f"population size must be >= 2 and its start and child iterations >= 1, got "
                                   f"{self.size!r}, {self.start_iters!r}, {self.child_iters!r}")


class Phase:
    """``parent``'s rule for at most ``num_iterations`` iterations of one phase.

    The check that ends the phase on its own count is not passed on, so ``parent`` counts only
    the iterations that ran; :attr:`parent_stopped` says whether ``parent`` itself ended it.
    """

    def __init__(self, parent: StoppingCriterion, num_iterations: int) -> None:
        self.parent, self.num_iterations, self.calls, self.parent_stopped = parent, int(num_iterations), 0, False

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        self.calls += 1
        if self.calls > self.num_iterations:
            return True
        self.parent_stopped = bool(self.parent(best_cost, evaluations))
        return self.parent_stopped


def _exhausted(stop: StoppingCriterion) -> bool:
    """True when a counted term of ``stop`` has nothing left (no further phase may start)."""
    left = [iterations_left(stop), evaluations_left(stop), time_left_s(stop)]
    return any(x is not None and x <= 0 for x in left)


def crossover(state: PlanningState, a: Queues, b: Queues, rng: np.random.Generator) -> Queues:
    """A child plan: parent ``a``'s picks inside a random x or z band, ``b``'s outside (module docstring)."""
    fruits = state.open_fruits()
    axis = 0 if rng.random() < 0.5 else 2
    lo_q, hi_q = np.sort(rng.uniform(0.0, 1.0, 2))
    lo, hi = np.quantile(state.pos[fruits, axis], [lo_q, hi_q])
    inside = {int(f) for f in fruits if lo <= state.pos[f, axis] <= hi}
    num_groups = len(a[2])
    keyed: list[list[tuple[float, int, int, int]]] = [[] for _ in range(num_groups)]
    for (qf, qa, ql), tag, keep_inside in ((a, 0, True), (b, 1, False)):
        for g in range(num_groups):
            for i in range(int(ql[g])):
                f = int(qf[g, i])
                if (f in inside) == keep_inside:
                    keyed[g].append(((i + 0.5) / ql[g], tag, f, int(qa[g, i])))
    cap = sum(len(k) for k in keyed) + 1
    cf, ca = np.full((num_groups, cap), -1, dtype=np.int64), np.full((num_groups, cap), -1, dtype=np.int64)
    cl = np.zeros(num_groups, dtype=np.int64)
    for g in range(num_groups):
        for j, (_, _, f, arm) in enumerate(sorted(keyed[g])):
            cf[g, j], ca[g, j] = f, arm
        cl[g] = len(keyed[g])
    return cf, ca, cl


def _tournament(pop: list[tuple[float, Queues]], rng: np.random.Generator) -> Queues:
    """The shorter of two members drawn at random."""
    i, j = rng.integers(len(pop), size=2)
    return pop[min(i, j, key=lambda k: pop[k][0])][1]


def _add(pop: list[tuple[float, Queues]], ms: float, plan: Queues, size: int) -> None:
    """Add a member unless its makespan is taken; drop the longest beyond ``size``."""
    if any(abs(ms - m) <= 1e-9 for m, _ in pop):
        return
    pop.append((ms, plan))
    pop.sort(key=lambda p: p[0])
    del pop[size:]


def population_search(state: PlanningState, starts: list[Queues], rng: np.random.Generator, stop: StoppingCriterion,
                      params: PopulationParams | None = None,
                      lns: LNSParams | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """The shortest plan of the population search from ``starts`` until ``stop``.

    Returns ``(qf, qa, ql, makespan, moves)`` as :func:`harvestplan.planners.lns.improve` does.
    """
    p = params or PopulationParams()
    pop: list[tuple[float, Queues]] = []
    moves = 0

    def educate(q: Queues, num_iterations: int) -> bool:
        nonlocal moves
        phase = Phase(stop, num_iterations)
        qf, qa, ql, ms, m = improve(state, *q, rng, phase, lns)
        moves += m
        _add(pop, ms, (qf, qa, ql), p.size)
        return not phase.parent_stopped and not _exhausted(stop)

    going = True
    for q in starts:
        if not (going and not _exhausted(stop)):
            break
        going = educate(q, p.start_iters)
    while going and pop:
        a, b = _tournament(pop, rng), _tournament(pop, rng)
        going = educate(crossover(state, a, b, rng), p.child_iters)
    ms, (qf, qa, ql) = pop[0]
    return qf, qa, ql, float(ms), moves
