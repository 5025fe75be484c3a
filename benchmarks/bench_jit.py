"""Compiled (numba, the ``[fast]`` extra) against interpreted (the core install) kernels, side by side.

    python benchmarks/bench_jit.py              # the demo's 25-fruit scene, paper robot
    python benchmarks/bench_jit.py --repeat 5

Each side runs in its own process: the interpreted one with numba hidden (``import numba``
fails there, as in a core install), the compiled one after :func:`warm_up` (compilation or
cache load, not timed). Times are CPU seconds (``time.process_time``) per call, the median of
``--repeat`` calls; the results (makespans) of both sides are printed too and must be equal.
Prints a markdown table with the ratio interpreted / compiled per operation.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

_CHILD = """
import json, sys
if {hide}:
    sys.modules["numba"] = None
sys.path.insert(0, {here!r})
import bench_jit
print(json.dumps(bench_jit.measure({repeat})))
"""


def _cpu(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return sorted(times)[len(times) // 2], out


def measure(repeat: int) -> dict[str, list[Any]]:
    """``{operation: [cpu_s, result]}`` in this process (compiled or not, whichever it is)."""
    import numpy as np

    import harvestplan as hp
    from harvestplan.cli.common import default_scene_path
    from harvestplan.planners.greedy import greedy_plan
    from harvestplan.planners.lns import improve
    from harvestplan.planners.state import PlanningState
    from harvestplan.planners.stop import MaxIterations
    from harvestplan.planners.warmup import warm_up
    from harvestplan.sim.plan import FastPlanEvaluator, execute_plan

    warm_up()
    robot, scene = hp.load_robot("paper"), hp.load_scene(default_scene_path())
    state = PlanningState.from_scene(robot, scene)
    plan = hp.solve(robot, scene, planner="greedy-plan").plan
    ev = FastPlanEvaluator(robot, scene)
    qf, qa, ql, _ = greedy_plan(state)
    ops: dict[str, Callable[[], Any]] = {
        "greedy plan (25 fruits, one plan)": lambda: float(greedy_plan(state)[3]),
        "greedy, online (solve + simulate)": lambda: hp.solve(robot, scene, planner="greedy").makespan_s,
        "whole-plan makespan (FastPlanEvaluator)": lambda: ev.makespan(plan),
        "reference simulator with trace (execute_plan)": lambda: execute_plan(robot, scene, plan).makespan_s,
        "LNS, 2 iterations of 100 moves": lambda: float(improve(state, qf.copy(), qa.copy(), ql.copy(),
                                                                 np.random.default_rng(0), MaxIterations(2))[3]),
    }
    return {name: list(_cpu(fn, repeat)) for name, fn in ops.items()}


def _side(hide_numba: bool, repeat: int) -> dict[str, list[Any]]:
    from pathlib import Path

    code = _CHILD.format(hide=hide_numba, here=str(Path(__file__).resolve().parent), repeat=repeat)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    """Run both sides and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="calls per operation (median reported)")
    args = ap.parse_args()
    compiled, interpreted = _side(False, args.repeat), _side(True, args.repeat)
    print(f"{_dt.date.today()} {platform.machine()} Python {platform.python_version()}, CPU s per call, "
          f"median of {args.repeat}")
    print("\n| operation | compiled | interpreted | ratio | same result |\n| --- | --- | --- | --- | --- |")
    for name, (c_s, c_out) in compiled.items():
        i_s, i_out = interpreted[name]
        print(f"| {name} | {c_s * 1e3:.2f} ms | {i_s * 1e3:.1f} ms | {i_s / max(c_s, 1e-9):.0f}x | "
              f"{'yes' if c_out == i_out else f'NO ({c_out!r} vs {i_out!r})'} |")


if __name__ == "__main__":
    main()
