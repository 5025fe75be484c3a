"""``best``: the anytime best-known reference; several starts raced by the local search of :mod:`harvestplan.planners.lns`.

:class:`BestPlanner` starts from the best of greedy over seven lookaheads, tao-ga and sim-ga
on scenes of at most 60 fruits, and from the three shortest distinct greedy plans on larger
ones. With several distinct starts it races them (each gets
an LNS of a share of the stop) and continues the winner with the rest of the stop. Under a
runtime stop the greedy starts get at most half of the time. It is the best-known reference used
in experiments and benchmarks. Under an iteration or evaluation stop of at least
``POPULATION_ABOVE_ITERS_PER_FRUIT`` LNS iterations per open fruit, on scenes above 60 fruits,
it runs the population search of :mod:`harvestplan.planners.population` instead of the race.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.greedy import greedy_portfolio, greedy_starts
from harvestplan.planners.lns import LNSPlanner, improve, within
from harvestplan.planners.population import PopulationParams, population_search
from harvestplan.planners.state import PlanningState, plan_from_arrays
from harvestplan.planners.stop import MaxIterations, MaxRuntime, Share, StoppingCriterion, time_left_s
from harvestplan.planners.stop.spec import evaluations_left, is_deterministic, iterations_left
from harvestplan.sim.plan import Plan

# greedy starts of best; lookahead 1 is left out: it makes the decisions of lookahead 0 (greedy.choose
# follows up only the one best candidate, which cannot change the pick), so it only cost time
BEST_LOOKAHEADS = (6, 3, 0, 2, 4, 9, 12)
# LNS iterations per open fruit from which an iteration or evaluation stop runs the population search
# (size 8) instead of the race on scenes above ga_max_fruits: the least measured work at which it beat the
# race on every tuning family at 100 and 200 fruits (docs/benchmarks.md, issue 10, session 10 round 2)
POPULATION_ABOVE_ITERS_PER_FRUIT = 120.0
AUTO_POPULATION = 8


def work_per_fruit(stop: StoppingCriterion, batch: int, fruits: int) -> float | None:
    """LNS iterations per open fruit that ``stop`` allows, or None when it depends on the clock or counts nothing.

    An evaluation term counts as ``evaluations / batch`` iterations (a batch makes ``batch`` moves).
    """
    if not is_deterministic(stop):
        return None
    its, evals = iterations_left(stop), evaluations_left(stop)
    counts = ([] if its is None else [float(its)]) + ([] if evals is None else [evals / batch])
    return min(counts) / max(1, fruits) if counts else None


class BestPlanner(LNSPlanner):
    """The anytime best-known reference: greedy, tao-ga and sim-ga starts raced by LNS, then LNS.

    The greedy starts (seven lookaheads) get at most half of a runtime stop; the GA starts
    run for at most ``ga_generations`` generations each (and 5 % and 15 % of a runtime stop),
    on scenes of at most ``ga_max_fruits`` fruits; ``stop`` then bounds the LNS (its iterations
    are LNS batches), and a runtime term bounds the whole call.

    Args:
        time_limit_s: Total planning time when the caller gives no ``stop``.
        ga_generations: Generation cap of each GA start.
        ga_max_fruits: Largest scene (open fruits) that gets the GA starts. On larger ones they
            did not beat the greedy start on the tuning scenes (sim-ga at 200 fruits returned
            the greedy plan, tao-ga a plan 20 % longer) and their share of the budget goes to
            the LNS instead (docs/benchmarks.md, issue 10).
        race_share: Share of the stop the race between the distinct starts gets (split evenly);
            the winner's LNS gets the rest (0: one LNS from the best start). A single LNS from
            the best start lost to lns on the demo scene (docs/benchmarks.md, session 6).
        large_starts: On scenes above ``ga_max_fruits`` (no GA starts) the race is between this
            many shortest distinct greedy plans (1: the shortest alone, no race). There the LNS
            stops improving after about 100 iterations, so the rest of the default stop gains
            more as other starts' descents (docs/benchmarks.md, issue 10, session 9).
        population: 0 (the default): the race above, or a population search of size 8 where
            ``population_above`` says so. Otherwise always a population search of this size
            (:func:`harvestplan.planners.population.population_search`) from every distinct greedy
            plan of the seven lookaheads, instead of the race; for long budgets (the best-known
            reference): at 100 fruits and 12000 iterations it found plans 1.2-1.5 % (tuning
            scenes) and 0.3-6.7 % (held out) shorter than the race (docs/benchmarks.md, issue 10,
            session 10).
        population_above: With ``population=0``: LNS iterations per open fruit from which an
            iteration or evaluation stop (``evaluations / batch`` iterations) runs the population
            search instead of the race, on scenes of more than ``ga_max_fruits`` open fruits (0:
            never). On smaller ones the race has the GA starts and the population did not beat it
            on the tuning scenes at 30-120 iterations a fruit. A stop with a runtime term always
            races: how many iterations a runtime allows depends on the machine, so the choice would
            not be deterministic. The default stop (4 s) therefore races.
        population_start_iters, population_child_iters: LNS iterations that educate each start
            and each child of the population search.
    """

    name = "best"
    warm_ups = None  # greedy, both GAs and the LNS

    def __init__(self, time_limit_s: float = 4.0, ga_generations: int = 100, ga_max_fruits: int = 60,
                 race_share: float = 0.3, large_starts: int = 3, population: int = 0,
                 population_start_iters: int = 300, population_child_iters: int = 150,
                 population_above: float = POPULATION_ABOVE_ITERS_PER_FRUIT, **lns: Any) -> None:
        super().__init__(time_limit_s, **lns)
        self.population = None if int(population) == 0 else PopulationParams(
            int(population), int(population_start_iters), int(population_child_iters))
        self.auto_population = PopulationParams(AUTO_POPULATION, int(population_start_iters), int(population_child_iters))
        if not float(population_above) >= 0.0:
            raise HarvestPlanError(f"population_above must be >= 0 iterations per fruit, got {population_above!r}")
        self.population_above = float(population_above)
        if not 0.0 <= race_share < 1.0:
            raise HarvestPlanError(f"race_share must be in [0, 1), got {race_share!r}")
        self.race_share = float(race_share)
        if int(large_starts) < 1:
            raise HarvestPlanError(f"large_starts must be >= 1, got {large_starts!r}")
        self.large_starts = int(large_starts)
        self.ga_generations = int(ga_generations)
        self.ga_max_fruits = int(ga_max_fruits)

    def starts(self, state: PlanningState, rng: np.random.Generator,
               stop: StoppingCriterion) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The distinct starting plans, best first: greedy's best, then tao-ga's and sim-ga's (small scenes).

        On larger scenes: the ``large_starts`` shortest distinct greedy plans.
        """
        from harvestplan.planners.sim_ga import SimGAPlanner
        from harvestplan.planners.tao_ga import TaoGAPlanner

        budget = time_left_s(stop)
        small = len(state.open_fruits()) <= self.ga_max_fruits
        deadline = None if budget is None else time.perf_counter() + 0.5 * budget
        if small:
            cands = [greedy_portfolio(state, BEST_LOOKAHEADS, deadline)[:3]]
        else:
            cands = [plan[:3] for plan in greedy_starts(state, BEST_LOOKAHEADS, deadline, self.large_starts)]
        if small:
            for planner, share in ((TaoGAPlanner(iterations=self.ga_generations), 0.05),
                                   (SimGAPlanner(iterations=self.ga_generations), 0.15)):
                sub = MaxIterations(self.ga_generations) if budget is None else MaxRuntime(share * budget)
                plan, _ = planner.plan_state(state, rng, sub)
                cands.append(plan.to_arrays())
        scored = sorted(((state.makespan(*q), i) for i, q in enumerate(cands)))  # stable: greedy first on ties
        out, seen = [], set()
        for ms, i in scored:
            if ms not in seen:
                seen.add(ms)
                out.append(cands[i])
        return out

    def start(self, state: PlanningState, rng: np.random.Generator,
              stop: StoppingCriterion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The best of :meth:`starts`."""
        return self.starts(state, rng, stop)[0]

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        """Race: each start gets ``race_share / len(starts)`` of the stop; the winner gets the rest.

        Or the population search, where :meth:`population_for` says so (``population``, ``population_above``).

        With one start (large scenes) or a stop that counts nothing (``NoImprovement`` alone),
        the whole stop goes to the LNS from the best start, as in :class:`LNSPlanner`.
        """
        stop = self.default_stop() if stop is None else stop
        population = self.population_for(state, stop)
        if population is not None:
            return self._population(state, rng, stop, population)
        budget = time_left_s(stop)
        t0 = time.perf_counter()
        starts = self.starts(state, rng, stop)
        start_ms = state.makespan(*starts[0])
        left = None if budget is None else budget - (time.perf_counter() - t0)
        whole = within(stop, left)
        moves, best = 0, starts[0]
        if len(starts) > 1 and self.race_share > 0 and Share(whole, 1.0).counted:
            raced: list[tuple[float, int, tuple[np.ndarray, np.ndarray, np.ndarray]]] = []
            for q in starts:
                qf, qa, ql, ms, m = improve(state, *q, rng, Share(whole, self.race_share / len(starts)), self.params)
                raced.append((ms, len(raced), (qf, qa, ql)))
                moves += m
            best = min(raced)[2]
        qf, qa, ql, ms, m = improve(state, *best, rng, whole, self.params)
        return plan_from_arrays(qf, qa, ql), {"start_makespan_s": start_ms, "predicted_makespan_s": ms,
                                              "moves": moves + m, "starts": len(starts)}

    def population_for(self, state: PlanningState, stop: StoppingCriterion) -> PopulationParams | None:
        """The population search's parameters for this call, or None for the race (``population_above``)."""
        fruits = len(state.open_fruits())
        if self.population is not None or self.population_above <= 0.0 or fruits <= self.ga_max_fruits:
            return self.population
        work = work_per_fruit(stop, self.params.batch, fruits)
        return self.auto_population if work is not None and work >= self.population_above else None

    def _population(self, state: PlanningState, rng: np.random.Generator, stop: StoppingCriterion,
                    params: PopulationParams) -> tuple[Plan, dict[str, Any]]:
        """The population search from every distinct greedy plan (the greedy starts get half of a runtime stop)."""
        budget = time_left_s(stop)
        t0 = time.perf_counter()
        deadline = None if budget is None else t0 + 0.5 * budget
        starts = [plan[:3] for plan in greedy_starts(state, BEST_LOOKAHEADS, deadline, len(BEST_LOOKAHEADS))]
        start_ms = state.makespan(*starts[0])
        left = None if budget is None else budget - (time.perf_counter() - t0)
        qf, qa, ql, ms, moves = population_search(state, starts, rng, within(stop, left), params, self.params)
        return plan_from_arrays(qf, qa, ql), {"start_makespan_s": start_ms, "predicted_makespan_s": ms,
                                              "moves": moves, "starts": len(starts), "population": params.size}
