"""How many LNS iterations ``best`` completes under a runtime stop, for the iteration stops that stand in for it (issue 10).

Run:  python benchmarks/bench_stop_calibration.py [--runs uniform:100:5100:4,overlap:100:5100:60]
          [--planner-seed 0] [--until HH:MM:SS]

Each run is ``family:fruits:seed:seconds``: ``best`` (its defaults) on ``make_scene(paper_robot(),
fruits, default_rng(seed), family)`` under ``MaxRuntime(seconds)``, after :func:`warm_up` (numba's
compilation is never counted). The row prints the LNS iterations it completed (its moves over the
batch size, summed over the race's starts and the winner's descent), the starts it raced, the
makespan, and the call's wall-clock and process CPU seconds. A runtime stop's figures depend on the
machine and its load: run it on one quiet core (``taskset -c 0``) to calibrate the iteration stops
that the figures elsewhere use (they are the same on any machine). ``--until`` skips a run that
would not end before that UTC time (a quiet window's end).
"""

from __future__ import annotations

import argparse
import time
from datetime import datetime, timezone

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.best import BestPlanner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxRuntime
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def seconds_to(until: str | None) -> float:
    """Seconds from now to ``until`` (``HH:MM[:SS]`` UTC today), or infinity without one."""
    if not until:
        return float("inf")
    now = datetime.now(timezone.utc)
    parts = [int(p) for p in until.split(":")] + [0]
    end = now.replace(hour=parts[0], minute=parts[1], second=parts[2], microsecond=0)
    return (end - now).total_seconds()


def calibrate(spec: str, planner_seed: int) -> str:
    """One markdown row: ``best`` under the runtime stop of ``spec`` (``family:fruits:seed:seconds``)."""
    family, n, seed, secs = spec.split(":")
    robot = paper_robot()
    state = PlanningState.from_scene(robot, make_scene(robot, int(n), np.random.default_rng(int(seed)), family))
    planner = BestPlanner()
    c0, w0 = time.process_time(), time.perf_counter()
    info = planner.plan_state(state, np.random.default_rng(planner_seed), MaxRuntime(float(secs)))[1]
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    iters = info["moves"] // planner.params.batch
    return (f"| {family} | {n} | {seed} | {float(secs):g} | {iters} | {iters / int(n):.1f} | {info['starts']} | "
            f"{info['predicted_makespan_s']:.2f} | {wall:.2f} | {cpu:.2f} |")


def main() -> None:
    """Print one markdown row per run."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="uniform:100:5100:4,clumps:100:5100:4,overlap:100:5100:4")
    ap.add_argument("--planner-seed", type=int, default=0)
    ap.add_argument("--until", default=None, help="skip runs that would end after this UTC time (HH:MM[:SS])")
    args = ap.parse_args()
    warm_up()
    print(f"machine: {machine_line()}\n")
    print("| family | fruits | scene seed | runtime s | LNS iterations | a fruit | starts | makespan s | wall s | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for spec in [s for s in args.runs.split(",") if s]:
        if float(spec.split(":")[3]) + 5.0 > seconds_to(args.until):
            print(f"| {spec}: skipped (would end after {args.until} UTC) |", flush=True)
            continue
        print(calibrate(spec, args.planner_seed), flush=True)


if __name__ == "__main__":
    main()
