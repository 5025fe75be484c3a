"""Which part of the lower bound binds, and how far below the proven optimum it is (small scenes).

Run:  python benchmarks/bench_bound_parts.py [--sizes 8,10] [--families uniform,clumps,overlap]
          [--seeds 1001,3000] [--dtime 5] [--exact-iters 3]

For each scene (seeds ``1001`` and ``3000 + size``: tuning seeds, not the held-out ones of
bench_gap.py) it prints the analytic bound, the height-window (Jackson) bound, the setup load
bound (beam gaps and the assignment bound), CP-SAT's proven bound after ``--dtime``
deterministic units on one worker (the same on every machine), the relaxation's incumbent,
the plan of ``exact`` after ``--exact-iters`` chunks (the optimum when it finishes) and
reference / best bound.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.cpsat import solve_relaxation
from harvestplan.planners.cpsat_model import analytic_bound, jackson_window_bound, relaxation, setup_load_bound
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def row(robot, kind: str, n: int, seed: int, dtime: float, exact_iters: int) -> str:  # noqa: ANN001
    """One markdown row for one scene."""
    sc = make_scene(robot, n, np.random.default_rng(seed), kind)
    st = PlanningState.from_scene(robot, sc)
    rel = relaxation(st)
    parts = (analytic_bound(rel), jackson_window_bound(rel), setup_load_bound(rel))
    t0 = time.process_time()
    cp = solve_relaxation(st, None, 1, 0, deterministic_time=dtime)
    cp_cpu = time.process_time() - t0
    ex = get_planner("exact").solve(robot, sc, seed=0, stop=MaxIterations(exact_iters))
    opt = ex.info.get("optimum_s")
    ref = ex.result.makespan_s
    lb = max(*parts, cp.cp_bound_s)
    return (f"| {kind} | {n} | {seed} | {parts[0]:.2f} | {parts[1]:.2f} | {parts[2]:.2f} | {cp.cp_bound_s:.2f} "
            f"({cp.status.lower()}, {cp_cpu:.1f} s) | {cp.relaxed_s:.2f} | {ref:.2f}{'' if opt else ' (not proven)'} | "
            f"{ref / lb:.3f} |")


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="8,10")
    ap.add_argument("--families", default="uniform,clumps,overlap")
    ap.add_argument("--seeds", default="1001,3000", help="fixed seeds; 3000 means 3000 + size")
    ap.add_argument("--dtime", type=float, default=5.0)
    ap.add_argument("--exact-iters", type=int, default=3)
    args = ap.parse_args()
    robot = paper_robot()
    warm_up()
    print(f"machine: {machine_line()}\n")
    print("| family | fruits | seed | analytic s | windows s | setup load s | CP-SAT bound s | relaxed s | "
          "exact s | exact / bound |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in args.families.split(","):
        for n in (int(t) for t in args.sizes.split(",")):
            for s in (int(t) for t in args.seeds.split(",")):
                print(row(robot, kind, n, s + n if s == 3000 else s, args.dtime, args.exact_iters), flush=True)


if __name__ == "__main__":
    main()
