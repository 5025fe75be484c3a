"""A population of LNS-educated plans with band crossover (HGS-like) against ``best`` at equal iterations (issue 10).

Run:  python benchmarks/bench_population.py [--scenes uniform:100:3100,overlap:100:3100] [--iters 12000]
          [--planner-seeds 0] [--size 8] [--init-iters 300] [--child-iters 150] [--best-too]

Each scene is ``family:fruits:seed`` (``make_scene(paper_robot(), fruits, default_rng(seed), family)``;
3000 + n: tuning, 5000 + n: bench_gap's held-out scenes). The population search is ``best``'s
``population`` option (:mod:`harvestplan.planners.population`, as PyVRP's HGS does it on our plan
form): the distinct greedy plans of ``best``'s seven lookaheads, each educated by the LNS for
``--init-iters`` iterations; then children of two parents (binary tournament on makespan) by a band
crossover (parent A's picks inside a random x or z band, B's outside), each educated for
``--child-iters`` iterations, kept unless a member has its makespan, the longest member leaving
beyond ``--size``.

Every LNS iteration counts against ``--iters`` (the stop is on iterations, so the figures are the
same on any machine); the row prints the population's best and, with ``--best-too``, ``best`` at
``MaxIterations(--iters)`` with the same planner seed, and the process CPU seconds of each.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.best import BestPlanner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def population_search(state: PlanningState, rng: np.random.Generator, iters: int, size: int, init_iters: int,
                      child_iters: int) -> float:
    """Best makespan of ``best``'s population search (:mod:`harvestplan.planners.population`) within ``iters``."""
    planner = BestPlanner(population=size, population_start_iters=init_iters, population_child_iters=child_iters)
    return float(planner.plan_state(state, rng, MaxIterations(iters))[1]["predicted_makespan_s"])


def main() -> None:
    """Print one markdown row per (scene, planner seed)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="uniform:100:3100,overlap:100:3100")
    ap.add_argument("--iters", type=int, default=12000)
    ap.add_argument("--planner-seeds", default="0")
    ap.add_argument("--size", type=int, default=8)
    ap.add_argument("--init-iters", type=int, default=300)
    ap.add_argument("--child-iters", type=int, default=150)
    ap.add_argument("--best-too", action="store_true", help="also run best at the same iteration stop")
    args = ap.parse_args()
    warm_up()
    robot = paper_robot()
    print(f"machine: {machine_line()}\n")
    print(f"population size {args.size}, init {args.init_iters}, child {args.child_iters} iterations\n")
    print("| scene | planner seed | iterations | population best s | CPU s | best s | CPU s |")
    print("|---|---|---|---|---|---|---|")
    for spec in [s for s in args.scenes.split(",") if s]:
        family, n, seed = spec.split(":")
        state = PlanningState.from_scene(robot, make_scene(robot, int(n), np.random.default_rng(int(seed)), family))
        for ps in [int(s) for s in args.planner_seeds.split(",") if s]:
            t0 = time.process_time()
            ms = population_search(state, np.random.default_rng(ps), args.iters, args.size, args.init_iters,
                                   args.child_iters)
            pop_s = time.process_time() - t0
            best_txt = "- | -"
            if args.best_too:
                t0 = time.process_time()
                b = BestPlanner(population_above=0.0).plan_state(state, np.random.default_rng(ps), MaxIterations(args.iters))[1]
                best_txt = f"{b['predicted_makespan_s']:.2f} | {time.process_time() - t0:.1f}"
            print(f"| {spec} | {ps} | {args.iters} | {ms:.2f} | {pop_s:.1f} | {best_txt} |", flush=True)


if __name__ == "__main__":
    main()
