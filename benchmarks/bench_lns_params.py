"""``best`` with changed LNS parameters at an iteration stop, over greedy, on tuning scenes (issue 10).

Run:  python benchmarks/bench_lns_params.py [--iters 180] [--params '{"t0_frac": 0.0}'] [--label base]
          [--seeds 3200,1001,1002,1003] [--fruits 200] [--family overlap] [--planner-seeds 0,1,2]
          [--best '{"large_starts": 1}']

Scenes ``make_scene(paper_robot(), fruits, default_rng(seed), family)`` for each ``--seeds``
(tuning seeds: 3000 + n and 1001-1003; the held-out ones are 5000 + n); for each planner seed,
``BestPlanner`` with ``LNSParams`` replaced by ``--params`` (JSON, e.g. ``'{"move_weights":
[1, 3, 1, 1, 1, 0, 1, 3, 3, 3]}'``) runs ``MaxIterations(--iters)`` (the same plan on every
machine; ``--best``: ``BestPlanner`` options, e.g. ``large_starts``) and its makespan over greedy's (lookahead 6) is printed with the process CPU seconds
(which depend on the load). The last line is the mean over all runs.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.best import BestPlanner
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def _ints(text: str) -> list[int]:
    return [int(t) for t in text.split(",") if t]


def main() -> None:
    """Print one line per scene (the planner seeds' ratios and CPU seconds) and the mean."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=180)
    ap.add_argument("--params", default="{}", help="LNSParams fields to replace (JSON object)")
    ap.add_argument("--label", default="run")
    ap.add_argument("--seeds", default="3200,1001,1002,1003")
    ap.add_argument("--fruits", type=int, default=200)
    ap.add_argument("--family", default="overlap")
    ap.add_argument("--planner-seeds", default="0,1,2")
    ap.add_argument("--best", default="{}", help="BestPlanner options (JSON object), e.g. large_starts")
    args = ap.parse_args()
    over = json.loads(args.params)
    if "move_weights" in over:
        over["move_weights"] = tuple(float(w) for w in over["move_weights"])
    warm_up()
    robot = paper_robot()
    print(f"machine: {machine_line()}")
    ratios = []
    for seed in _ints(args.seeds):
        state = PlanningState.from_scene(robot, make_scene(robot, args.fruits, np.random.default_rng(seed), args.family))
        greedy = greedy_plan(state, 6)[3]
        row = []
        for ps in _ints(args.planner_seeds):
            planner = BestPlanner(**json.loads(args.best))
            planner.params = replace(planner.params, **over)
            t0 = time.process_time()
            _plan, info = planner.plan_state(state, np.random.default_rng(ps), MaxIterations(args.iters))
            ratios.append(info["predicted_makespan_s"] / greedy)
            row.append(f"{ratios[-1]:.4f} ({time.process_time() - t0:.1f} s)")
        print(args.label, seed, " ".join(row), flush=True)
    print(args.label, "MEAN", f"{np.mean(ratios):.4f}", flush=True)


if __name__ == "__main__":
    main()
