"""Is the best-known reference converged? ``best`` at growing iteration stops and several planner seeds (issue 10).

Run:  python benchmarks/bench_converged.py [--sizes 25,50] [--families uniform,clumps,overlap]
          [--iters 1500,6000,24000] [--planner-seeds 0,1,2] [--seed0 5000] [--best '{"population": 8}']

On bench_gap's held-out scenes (``make_scene(paper_robot(), n, default_rng(seed0 + n), family)``)
``best`` runs ``MaxIterations(i)`` for each ``--iters`` and planner seed (the same plans on any
machine). Each row prints the makespan per seed and the best over seeds, and the process CPU
seconds (which depend on the load): when 16x the iterations and other seeds find nothing
shorter, the search side of best-known / bound is converged and the gap is the bound's.
``--best`` passes ``BestPlanner`` options (JSON), e.g. ``{"population": 8}``: the population search
that gave session 10's 100-fruit best-known plans (docs/benchmarks.md, issue 10). Without it
``best``'s default runs that search on scenes above 60 fruits from 120 iterations a fruit
(``POPULATION_ABOVE_ITERS_PER_FRUIT``); ``{"population_above": 0}`` keeps the race there, as the
runs before session 10's round 2 did.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.best import BestPlanner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def _ints(text: str) -> list[int]:
    return [int(t) for t in text.split(",") if t]


def main() -> None:
    """Print one markdown row per (family, size, iterations)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="25,50")
    ap.add_argument("--families", default="uniform,clumps,overlap")
    ap.add_argument("--iters", default="1500,6000,24000")
    ap.add_argument("--planner-seeds", default="0,1,2")
    ap.add_argument("--seed0", type=int, default=5000)
    ap.add_argument("--best", default="{}", help="BestPlanner options (JSON object), e.g. population")
    args = ap.parse_args()
    options = json.loads(args.best)
    warm_up()
    robot = paper_robot()
    print(f"machine: {machine_line()}\n")
    print("| family | fruits | iterations | makespan s per planner seed | best s | CPU s (all seeds) |")
    print("|---|---|---|---|---|---|")
    for kind in [f for f in args.families.split(",") if f]:
        for n in _ints(args.sizes):
            scene = make_scene(robot, n, np.random.default_rng(args.seed0 + n), kind)
            state = PlanningState.from_scene(robot, scene)
            for iters in _ints(args.iters):
                t0 = time.process_time()
                spans = [BestPlanner(**options).plan_state(state, np.random.default_rng(ps), MaxIterations(iters))[1]
                         ["predicted_makespan_s"] for ps in _ints(args.planner_seeds)]
                print(f"| {kind} | {n} | {iters} | {' / '.join(f'{m:.2f}' for m in spans)} | {min(spans):.2f} "
                      f"| {time.process_time() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    main()
