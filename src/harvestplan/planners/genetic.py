"""The double-chromosome genetic algorithm of the paper's ref. [32], fitness left open.

Chromosomes (one individual; ``m`` open fruits, ``n`` fruits in the scene):

* **chromosome 1**, ``order [m]``: a permutation of the open fruit ids, the visiting order;
* **chromosome 2**, ``assign [n]``: the global arm id of every open fruit (``-1`` for the
  rest), always one of the arms that can reach it.

Decoding (:func:`decode`): each arm's sequence is the fruits assigned to it, in chromosome-1
order; each group then alternates between its arms' sequences (the rule of
:meth:`harvestplan.sim.plan.Plan.from_arm_sequences`, Fig. 2e: one arm approaches while its
sibling retracts and places). The result is a plan in kernel form.

Operators (all in numba; random numbers are drawn by the caller's ``numpy`` Generator):

* selection: binary tournament;
* crossover (probability ``p_crossover``): order crossover (OX) on chromosome 1, uniform
  crossover on chromosome 2 (each gene from either parent, so it stays reachable);
* mutation (probability ``p_mutation`` each): swap or inversion on chromosome 1, and
  reassignment of one fruit to a random arm that can reach it on chromosome 2;
* elitism: the ``num_elite`` best survive unchanged.

The population is evaluated by a batch fitness function ``fitness(order [P, m], assign [P, n])
-> [P]`` (lower is better): :mod:`harvestplan.planners.tao_ga` uses the paper's MTSP model,
:mod:`harvestplan.planners.sim_ga` the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.util.jit import njit


@dataclass(frozen=True)
class GAParams:
    """GA parameters; defaults are the paper's for ref. [32] (Sec. 4.2: 50, 500, 0.8, 0.3).

    Attributes:
        population: Individuals per generation.
        iterations: Generations.
        p_crossover: Probability that a child comes from crossover (else a parent copy).
        p_mutation: Probability of each mutation (order, assignment) per child.
        num_elite: Best individuals copied unchanged into the next generation.
    """

    population: int = 50
    iterations: int = 500
    p_crossover: float = 0.8
    p_mutation: float = 0.3
    num_elite: int = 2

    def __post_init__(self) -> None:
        if self.population < 2 or self.iterations < 0:
            raise HarvestPlanError("GA population must be >= 2 and iterations >= 0")
        if not (0 <= self.p_crossover <= 1 and 0 <= self.p_mutation <= 1):
            raise HarvestPlanError("GA probabilities p_crossover and p_mutation must lie in [0, 1]")
        if not 0 <= self.num_elite < self.population:
            raise HarvestPlanError("GA num_elite must be >= 0 and smaller than the population")


def reach_table(reach: np.ndarray, fruits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(arms [n, A], count [n])``: for each fruit the arms that reach it (padded with -1)."""
    n, num_arms = reach.shape
    arms = np.full((n, num_arms), -1, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    for f in fruits:
        ids = np.flatnonzero(reach[f])
        arms[f, : len(ids)] = ids
        count[f] = len(ids)
    return arms, count


def random_population(fruits: np.ndarray, n: int, arms: np.ndarray, count: np.ndarray, size: int,
                      rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``size`` random individuals: random orders, random reachable arms."""
    order = np.stack([rng.permutation(fruits) for _ in range(size)]) if len(fruits) else np.zeros((size, 0), np.int64)
    assign = np.full((size, n), -1, dtype=np.int64)
    for f in fruits:
        assign[:, f] = arms[f, rng.integers(0, count[f], size)]
    return order.astype(np.int64), assign


@njit(cache=True)
def decode(order: np.ndarray, assign: np.ndarray, arm_group: np.ndarray, grp_off: np.ndarray,
           qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> None:
    """Write the plan of one individual into ``qf, qa [G, >= m]`` and ``ql [G]`` (see module docstring)."""
    num_arms = arm_group.shape[0]
    m = order.shape[0]
    seq = np.empty((num_arms, m), dtype=np.int64)
    slen = np.zeros(num_arms, dtype=np.int64)
    for i in range(m):
        f = order[i]
        a = assign[f]
        seq[a, slen[a]] = f
        slen[a] += 1
    for g in range(grp_off.shape[0] - 1):
        lo, hi = grp_off[g], grp_off[g + 1]
        ptr = np.zeros(hi - lo, dtype=np.int64)
        k = 0
        left = 0
        for a in range(lo, hi):
            left += slen[a]
        turn = 0
        while left > 0:
            a = lo + turn % (hi - lo)
            turn += 1
            if ptr[a - lo] < slen[a]:
                qf[g, k] = seq[a, ptr[a - lo]]
                qa[g, k] = a
                ptr[a - lo] += 1
                k += 1
                left -= 1
        ql[g] = k


@njit(cache=True)
def _tournament(fit: np.ndarray, r1: float, r2: float) -> int:
    p = fit.shape[0]
    i, j = min(int(r1 * p), p - 1), min(int(r2 * p), p - 1)
    return i if fit[i] <= fit[j] else j


@njit(cache=True)
def _order_crossover(pa: np.ndarray, pb: np.ndarray, r1: float, r2: float, child: np.ndarray,
                     used: np.ndarray) -> None:
    """OX: keep ``pa[c1:c2]`` in place, fill the rest with ``pb``'s genes in ``pb``'s order from ``c2``."""
    m = pa.shape[0]
    c1, c2 = min(int(r1 * m), m - 1), min(int(r2 * m), m - 1)
    if c1 > c2:
        c1, c2 = c2, c1
    c2 += 1
    for i in range(m):
        used[pa[i]] = False
    for i in range(c1, c2):
        child[i] = pa[i]
        used[pa[i]] = True
    k = c2 % m
    for s in range(m):
        gene = pb[(c2 + s) % m]
        if not used[gene]:
            child[k] = gene
            used[gene] = True
            k = (k + 1) % m


@njit(cache=True)
def _mutate_order(child: np.ndarray, r_kind: float, r1: float, r2: float) -> None:
    m = child.shape[0]
    i, j = min(int(r1 * m), m - 1), min(int(r2 * m), m - 1)
    if r_kind < 0.5:
        child[i], child[j] = child[j], child[i]
    else:
        if i > j:
            i, j = j, i
        while i < j:
            child[i], child[j] = child[j], child[i]
            i += 1
            j -= 1


@njit(cache=True)
def breed(order: np.ndarray, assign: np.ndarray, fit: np.ndarray, rnd: np.ndarray, umask: np.ndarray,
          arms: np.ndarray, count: np.ndarray, p_crossover: float, p_mutation: float,
          num_elite: int) -> tuple[np.ndarray, np.ndarray]:
    """The next generation (elites first). ``rnd [P, 12]`` and ``umask [P, n]`` are uniform(0, 1)."""
    p, m = order.shape
    new_order = np.empty_like(order)
    new_assign = np.empty_like(assign)
    used = np.zeros(assign.shape[1], dtype=np.bool_)
    elite = np.argsort(fit, kind="mergesort")[:num_elite]
    for e in range(num_elite):
        new_order[e] = order[elite[e]]
        new_assign[e] = assign[elite[e]]
    for c in range(num_elite, p):
        r = rnd[c]
        a = _tournament(fit, r[0], r[1])
        b = _tournament(fit, r[2], r[3])
        if r[4] < p_crossover and m > 1:
            _order_crossover(order[a], order[b], r[5], r[6], new_order[c], used)
            for f in range(assign.shape[1]):
                new_assign[c, f] = assign[a, f] if umask[c, f] < 0.5 else assign[b, f]
        else:
            new_order[c] = order[a]
            new_assign[c] = assign[a]
        if r[7] < p_mutation and m > 1:
            _mutate_order(new_order[c], r[8], r[9], r[10])
        if r[11] < p_mutation and m > 0:
            f = new_order[c, min(int(r[9] * m), m - 1)]
            new_assign[c, f] = arms[f, min(int(r[10] * count[f]), count[f] - 1)]
    return new_order, new_assign


@dataclass
class GAResult:
    """Best individual found and how the search went."""

    order: np.ndarray
    assign: np.ndarray
    fitness: float
    generations: int
    history: list[float]


def run_ga(order: np.ndarray, assign: np.ndarray, fitness: Callable[[np.ndarray, np.ndarray], np.ndarray],
           arms: np.ndarray, count: np.ndarray, params: GAParams, rng: np.random.Generator,
           stop: StoppingCriterion | None = None) -> GAResult:
    """Evolve an initial population ``order [P, m]``, ``assign [P, n]`` (see the module docstring).

    Stops after ``params.iterations`` generations or earlier when ``stop`` says so (called
    before each generation with the best fitness and the individuals evaluated since). The
    random numbers come from ``rng`` only, so with a deterministic ``stop`` the result is too.
    """
    fit = fitness(order, assign)
    history = [float(fit.min())]
    evaluations = len(fit)
    gen = 0
    p, n = assign.shape
    while gen < params.iterations:
        if stop is not None and stop(float(fit.min()), evaluations):
            break
        rnd = rng.random((p, 12))
        umask = rng.random((p, n))
        order, assign = breed(order, assign, fit, rnd, umask, arms, count, params.p_crossover, params.p_mutation,
                              params.num_elite)
        fit = fitness(order, assign)
        evaluations = len(fit)
        history.append(float(fit.min()))
        gen += 1
    best = int(np.argmin(fit))
    return GAResult(order[best].copy(), assign[best].copy(), float(fit[best]), gen, history)
