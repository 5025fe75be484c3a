"""Planner benchmarks: calculation time (25/50/100 fruits) and a quality table with lower-bound gaps.

Run:  python benchmarks/bench_planners.py [--seeds 10] [--out results.md]

(a) calculation time of each planner (default options, after a warm-up that compiles numba);
(b) every planner on seeded uniform 25- and 50-fruit scenes, static and dynamic (the paper's
    retries, p = 0.2): mean makespan, mean remaining fruits, and the mean gap of the makespan
    to the CP-SAT lower bound of the static layout (only meaningful for complete runs).
Prints markdown tables (ratios and means, no assertions).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from harvestplan.planners.cpsat import lower_bound
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene, with_retries

CALC_PLANNERS = ["random", "nearest", "greedy", "greedy-plan", "tao-ga", "sim-ga", "lns", "best", "cpsat"]
QUALITY = {  # name -> options used in the quality table
    "random": {}, "nearest": {}, "greedy": {}, "greedy-plan": {}, "tao-ga": {}, "tao-ga-replan": {},
    "sim-ga": {}, "lns": {"time_limit_s": 1.0}, "best": {"time_limit_s": 2.0}, "cpsat": {"time_limit_s": 2.0},
}


def calc_times(robot, sizes=(25, 50, 100)) -> list[str]:  # noqa: ANN001
    """Markdown rows: planning time per planner and size (one seeded scene each)."""
    warm = make_scene(robot, 10, np.random.default_rng(0))
    for name in CALC_PLANNERS:
        get_planner(name).solve(robot, warm, seed=0)
    rows = ["| planner | " + " | ".join(f"{n} fruits: calc s (makespan s)" for n in sizes) + " |",
            "|---|" + "---|" * len(sizes)]
    for name in CALC_PLANNERS:
        cells = []
        for n in sizes:
            scene = make_scene(robot, n, np.random.default_rng(n))
            res = get_planner(name).solve(robot, scene, seed=0).result
            cells.append(f"{res.planning_time_s:.3f} ({res.makespan_s:.1f})")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return rows


def quality(robot, seeds: int, sizes=(25, 50)) -> list[str]:  # noqa: ANN001
    """Markdown rows: mean makespan, remaining, gap to the lower bound, static and dynamic."""
    rows = ["| fruits | planner | static makespan s | static gap to LB | dynamic makespan s | dynamic remaining |"
            " dynamic attempts | dynamic gap to retry-valid LB (complete runs) |", "|---|---|---|---|---|---|---|---|"]
    for n in sizes:
        lbs, stats = [], {k: {"s": [], "d": [], "r": [], "a": [], "gs": [], "gd": []} for k in QUALITY}
        for seed in range(seeds):
            static = make_scene(robot, n, np.random.default_rng(10_000 + seed))
            dynamic = with_retries(static, np.random.default_rng(20_000 + seed), 0.2)
            lb = lower_bound(robot, static, time_limit_s=5.0).lower_bound_s
            # the default (arms) relaxation is proven for runs that attempt each fruit once;
            # runs with retries are held against the beam relaxation, which stays valid for them
            lb_retry = lower_bound(robot, static, time_limit_s=5.0, model="beam").lower_bound_s
            lbs.append(lb)
            for name, opts in QUALITY.items():
                st = stats[name]
                s = get_planner(name, **opts).solve(robot, static, seed=seed).result
                d = get_planner(name, **opts).solve(robot, dynamic, seed=seed).result
                st["s"].append(s.makespan_s)
                st["gs"].append(s.makespan_s / lb - 1)
                st["d"].append(d.makespan_s)
                st["r"].append(d.remaining)
                st["a"].append(d.attempts)
                if d.remaining == 0:
                    st["gd"].append(d.makespan_s / lb_retry - 1)
        rows.append(f"| {n} | *lower bound* | {np.mean(lbs):.1f} | | | | | |")
        for name, st in stats.items():
            gd = f"{100 * np.mean(st['gd']):.1f} % ({len(st['gd'])} runs)" if st["gd"] else "-"
            rows.append(f"| {n} | {name} | {np.mean(st['s']):.1f} | {100 * np.mean(st['gs']):.1f} % | "
                        f"{np.mean(st['d']):.1f} | {np.mean(st['r']):.1f} | {np.mean(st['a']):.1f} | {gd} |")
    return rows


def main() -> None:
    """Run both benchmarks and print (and optionally write) markdown."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", default="")
    args = ap.parse_args()
    robot = paper_robot()
    t0 = time.perf_counter()
    lines = [f"machine: {platform.processor() or platform.machine()}, {platform.system()}, Python {platform.python_version()}",
             "", "### Calculation time (one core, default options)", "", *calc_times(robot), "",
             f"### Quality ({args.seeds} seeds per size; uniform scenes; dynamic = retries p=0.2)", "",
             *quality(robot, args.seeds), "", f"total benchmark time {time.perf_counter() - t0:.0f} s"]
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
