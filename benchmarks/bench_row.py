"""Row speed: a 50 m orchard row of about 5,000 fruits planned and simulated with greedy.

    python benchmarks/bench_row.py                      # paper robot, 50 m at 100 fruit/m
    python benchmarks/bench_row.py --length-m 20 --robot 3x4

Stop-and-go (whole windows, no dwell cap; or ``--speed V`` for continuous motion): every window is planned by the ``greedy``
planner and run in the one simulator (``harvestplan.rows.windows.run_stop_and_go``). The
numba kernels are compiled first on a 2 m row (not timed). The process is pinned to one core
when the platform allows it. Prints fruits, wall time, fruit/s of the run, and the ratio of
the wall time to the issue's goal (at most 60 s on one core).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import time

import numpy as np

from harvestplan.experiments.rows import RowJob, job_robot
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import load_robot
from harvestplan.rows.continuous import run_continuous
from harvestplan.rows.windows import AdvanceRule, run_stop_and_go
from harvestplan.scene.row import orchard_row

GOAL_S = 60.0


def _profile_run(robot, row, planner, scale: float, seed: int):  # noqa: ANN001, ANN202
    """The row's work profile on the planner's model (one stop-and-go run), then one continuous run on it."""
    from harvestplan.rows.profiles import pace_profile, work_profile
    from harvestplan.rows.tuning import LEAD_FRACTION
    from harvestplan.rows.windows import window_m

    x_lo, x_hi = window_m(robot)
    lead = LEAD_FRACTION * (x_hi - x_lo)
    stops_x, pace = work_profile(robot, row.public(), planner, seed)
    cap = min(0.95 * robot.axis_x.v_max_mps, robot.platform_or_default.v_max_mps)
    prof = pace_profile(robot, stops_x, pace, scale, -x_hi + lead, row.length_m + (x_hi - x_lo) + x_hi - lead, cap)
    return run_continuous(robot, row, planner, prof, seed=seed, lead_m=lead)


def main() -> None:
    """Run the benchmark and print its figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="paper", help="built-in robot, TOML file, or GxK layout")
    ap.add_argument("--length-m", type=float, default=50.0)
    ap.add_argument("--density", type=float, default=100.0, help="fruit per metre")
    ap.add_argument("--planner", default="greedy")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speed", type=float, default=None, help="continuous motion at this speed (m/s) instead")
    ap.add_argument("--profile-scale", type=float, default=None,
                    help="continuous motion with the speed profile at this pace scale (its work run timed too)")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    g, sep, k = args.robot.partition("x")
    robot = job_robot(RowJob(args.robot, args.density)) if sep and g.isdigit() and k.isdigit() else load_robot(args.robot)
    planner = get_planner(args.planner)
    run_stop_and_go(robot, orchard_row(np.random.default_rng(99), length_m=2.0, fruits_per_m=args.density), planner)
    row = orchard_row(np.random.default_rng([16, args.seed]), length_m=args.length_m, fruits_per_m=args.density)
    t0, c0 = time.perf_counter(), time.process_time()
    if args.profile_scale is not None:
        res = _profile_run(robot, row, planner, args.profile_scale, args.seed)
    elif args.speed is None:
        res = run_stop_and_go(robot, row, planner, AdvanceRule(), seed=args.seed)
    else:
        res = run_continuous(robot, row, planner, args.speed, seed=args.seed)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"{_dt.date.today()} {platform.node()} {platform.processor() or platform.machine()}, one core")
    print(f"robot {robot.name}, row {row.length_m:g} m, {row.num_fruits} fruits, planner {args.planner}")
    print(f"wall {wall:.1f} s (CPU {cpu:.1f} s), {len(res.stops)} stops, planning {res.planning_time_s:.1f} s")
    print(f"run: {res.summary()}")
    print(f"goal <= {GOAL_S:.0f} s: wall / goal = {wall / GOAL_S:.2f}, CPU / goal = {cpu / GOAL_S:.2f}")


if __name__ == "__main__":
    main()
