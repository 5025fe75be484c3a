"""Search planners side by side on the held-out families with deterministic (work) stops, CPU measured (issue 11).

    python benchmarks/bench_search_work.py '{"ppo-search 1 s": ["ppo-search", {"max_evaluations": 12000}, null],
                                              "best 4 s": ["best", {}, 600]}' 25 [scenes_per_family]

Each entry is ``label: [planner, options, stop iterations or null]``. A wall-clock budget buys
a loaded machine's planner a fraction of the moves it gets on an idle core, so on a shared
machine the ``ppo-search (1 s) <= best (4 s)`` goal is compared here at work budgets that
cost about 1 s and 4 s of CPU on one core (``time.process_time``, printed next to each mean):
the same moves, and the same plans, under any load. Scenes: those of
``benchmarks/bench_quality.py`` (held-out families, seeds 3,000,000 + i).
"""

from __future__ import annotations

import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from bench_quality import HELD_OUT, scenes_for  # noqa: E402

from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.planners.stop import MaxIterations  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402


def main() -> None:
    """Print, per entry and size, the mean makespan, the mean CPU seconds and the per-scene makespans."""
    torch.set_num_threads(1)
    robot = paper_robot()
    spec = json.loads(sys.argv[1])
    sizes = [int(x) for x in sys.argv[2].split(",")]
    count = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    for label, (name, opts, iters) in spec.items():
        p = get_planner(name, **opts)
        p.solve(robot, make_scene(robot, 10, np.random.default_rng(0)), seed=0,
                stop=None if iters is None else MaxIterations(2))  # load and compile first
        for n in sizes:
            spans, cpu = [], []
            for fam in HELD_OUT:
                for sc in scenes_for(robot, fam, n, count, False):
                    c0 = time.process_time()
                    r = p.solve(robot, sc, seed=0, stop=None if iters is None else MaxIterations(iters))
                    cpu.append(time.process_time() - c0)
                    spans.append(r.result.makespan_s)
            print(f"{label:28s} n={n:3d} mean {np.mean(spans):7.2f}  cpu {np.mean(cpu):5.2f} s  "
                  f"{[round(x, 1) for x in spans]}", flush=True)


if __name__ == "__main__":
    main()
