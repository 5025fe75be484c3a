"""CPU cost of the plan executor, of an LNS iteration and of greedy's portfolio (issue 10, session 9).

Run:  python benchmarks/bench_kernel_speed.py TAG
      PYTHONPATH=/path/to/other/tree/src python benchmarks/bench_kernel_speed.py TAG   (before / after)

On the tuning scenes ``make_scene(paper_robot(), n, default_rng(3000 + n), family)`` (25, 50, 100
and 200 fruits, three families; 25 and 50 since session 10) it prints, in process CPU seconds (they depend on the load less than wall
time does): the greedy portfolio of ``best``'s seven lookaheads, one run of its plan
(``PlanningState.makespan``, called from Python) and an LNS iteration (``improve`` at
``MaxIterations(1200)`` at 25 fruits, 600 at 50, 300 at 100, 150 at 200), with the LNS makespan, which must be the same
on both trees when a change is meant to keep results bit for bit.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from harvestplan.planners.best import BEST_LOOKAHEADS
from harvestplan.planners.greedy import greedy_portfolio
from harvestplan.planners.lns import improve
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def main() -> None:
    """Print one line per (family, size), prefixed with the tag of the command line."""
    tag = sys.argv[1] if len(sys.argv) > 1 else "run"
    warm_up()
    robot = paper_robot()
    for family in ("overlap", "uniform", "clumps"):
        for n, iters in ((25, 1200), (50, 600), (100, 300), (200, 150)):
            state = PlanningState.from_scene(robot, make_scene(robot, n, np.random.default_rng(3000 + n), family))
            t0 = time.process_time()
            qf, qa, ql, _ = greedy_portfolio(state, BEST_LOOKAHEADS)
            greedy_s = time.process_time() - t0
            t0 = time.process_time()
            for _ in range(300):
                state.makespan(qf, qa, ql)
            run_s = (time.process_time() - t0) / 300
            t0 = time.process_time()
            out = improve(state, qf, qa, ql, np.random.default_rng(0), MaxIterations(iters))
            lns_s = time.process_time() - t0
            print(f"{tag} {family} {n}: greedy portfolio (7 lookaheads) {greedy_s:.3f} CPU s, one plan run "
                  f"{run_s * 1e6:.0f} us, LNS {lns_s / iters * 1e3:.2f} CPU ms per iteration ({iters} iterations, "
                  f"makespan {out[3]:.4f})", flush=True)


if __name__ == "__main__":
    main()
