"""best against lns at the same evaluation stop: one LNS from the best start, or the race of the starts.

Run:  python benchmarks/bench_best_race.py [--scenes demo,uniform:25,clumps:25,overlap:25,uniform:50,clumps:50,overlap:50]
          [--seeds 0,1,2] [--evaluations 60000] [--shares 0,0.3]

``demo`` is the README's demo scene; ``family:n`` the tuning scene of ``bench_gap.py``'s families
(seed 3000 + n). Prints a markdown table of makespans (s), each the mean over the planner seeds,
for ``lns`` and ``best`` with each race share (0: one LNS from the best start). Deterministic:
evaluation stops, no clock.
"""

from __future__ import annotations

import argparse

import numpy as np

from harvestplan.planners.best import BestPlanner
from harvestplan.planners.lns import LNSPlanner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxEvaluations
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def _state(robot, spec: str) -> PlanningState:  # noqa: ANN001
    if spec == "demo":
        from harvestplan.cli.common import get_scene

        sc = get_scene(None, robot, None, 0, "clustered", False)
    else:
        kind, n = spec.split(":")
        sc = make_scene(robot, int(n), np.random.default_rng(3000 + int(n)), kind)
    return PlanningState.from_scene(robot, sc.public())


def _mean_makespan(planner, state: PlanningState, seeds: list[int], evaluations: int) -> float:  # noqa: ANN001
    out = []
    for s in seeds:
        plan, _ = planner.plan_state(state, np.random.default_rng(s), MaxEvaluations(evaluations))
        out.append(state.makespan(*plan.to_arrays()))
    return float(np.mean(out))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="demo,uniform:25,clumps:25,overlap:25,uniform:50,clumps:50,overlap:50")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--evaluations", type=int, default=60000)
    ap.add_argument("--shares", default="0,0.3")
    args = ap.parse_args()
    robot = paper_robot()
    seeds = [int(s) for s in args.seeds.split(",")]
    shares = [float(s) for s in args.shares.split(",")]
    print(f"seeds {seeds}, MaxEvaluations({args.evaluations})\n")
    print("| scene | lns | " + " | ".join(f"best (race {s:g})" for s in shares) + " |")
    print("|---|---|" + "---|" * len(shares))
    for spec in args.scenes.split(","):
        state = _state(robot, spec)
        row = [_mean_makespan(LNSPlanner(), state, seeds, args.evaluations)]
        row += [_mean_makespan(BestPlanner(race_share=s), state, seeds, args.evaluations) for s in shares]
        print(f"| {spec} | " + " | ".join(f"{v:.2f}" for v in row) + " |", flush=True)


if __name__ == "__main__":
    main()
