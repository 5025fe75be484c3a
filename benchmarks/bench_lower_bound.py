"""Lower-bound benchmark: the old (beam) and new (arms) CP-SAT relaxations against the best-known plans.

Run:  python benchmarks/bench_lower_bound.py [--seeds 10] [--time-limit 5] [--best-budget 4]

For seeded uniform 25- and 50-fruit scenes (the quality table's scenes, seeds 10000 + k) and
the built-in clustered demo scene (scene/data/demo25.csv): the bound of each model after
``--time-limit`` s of CP-SAT on one worker, the makespan of the ``best`` planner, and the gap
``best / bound - 1``. Prints a markdown table (means; no assertions).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import harvestplan.scene as scene_pkg
from harvestplan.planners.cpsat import lower_bound
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.io import load_scene


def measure(robot, scene, time_limit_s: float, best_budget_s: float,  # noqa: ANN001
            seed: int) -> tuple[float, float, float]:
    """(old bound, new bound, best makespan) on one scene."""
    old = lower_bound(robot, scene, time_limit_s=time_limit_s, model="beam").lower_bound_s
    new = lower_bound(robot, scene, time_limit_s=time_limit_s, model="arms").lower_bound_s
    best = get_planner("best", time_limit_s=best_budget_s).solve(robot, scene, seed=seed).result.makespan_s
    return old, new, best


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--best-budget", type=float, default=4.0)
    args = ap.parse_args()
    robot = paper_robot()
    get_planner("best", time_limit_s=0.2).solve(robot, make_scene(robot, 8, np.random.default_rng(0)), seed=0)  # compile
    t0 = time.perf_counter()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}; "
          f"CP-SAT {args.time_limit:g} s, 1 worker; best planner {args.best_budget:g} s")
    print("| scenes | old bound s | new bound s | best makespan s | gap to old | gap to new |")
    print("|---|---|---|---|---|---|")
    cases: list[tuple[str, list]] = []
    for n in (25, 50):
        cases.append((f"uniform {n} ({args.seeds} seeds)",
                      [(make_scene(robot, n, np.random.default_rng(10_000 + k)), k) for k in range(args.seeds)]))
    demo = load_scene(Path(scene_pkg.__file__).parent / "data" / "demo25.csv")
    cases.append(("demo25.csv (clustered)", [(demo, 0)]))
    for label, scenes in cases:
        rows = np.array([measure(robot, s, args.time_limit, args.best_budget, k) for s, k in scenes])
        old, new, best = rows[:, 0], rows[:, 1], rows[:, 2]
        print(f"| {label} | {old.mean():.1f} | {new.mean():.1f} | {best.mean():.1f} | "
              f"{100 * np.mean(best / old - 1):.1f} % | {100 * np.mean(best / new - 1):.1f} % |", flush=True)
    print(f"\ntotal benchmark time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
