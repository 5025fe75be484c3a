"""Simulator speed: full episodes of fixed random plans, compiled path vs reference path.

    python benchmarks/bench_sim.py            # 25, 50, 100, 200 fruits, paper robot
    python benchmarks/bench_sim.py --seconds 0.5 --repeats 1 --sizes 25 50

For each size, one uniform scene and a fixed random plan (every fruit given to a random arm
that reaches it, each arm's fruits in random order, a group alternating between its arms)
are executed again and again:

* ``fast``: :meth:`FastPlanEvaluator.makespan_arrays` on the plan in kernel form, the way
  search planners call it (one compiled call per episode, makespan only);
* ``reference``: :func:`execute_plan` with ``record_trace=False`` (the step-by-step
  simulator driven from Python), and with the trace recorded (what a planner reports).

The process is pinned to one core when the platform allows it. Prints episodes per second,
microseconds per episode and the fast/reference ratio; the issue's target is at most 100 us
per 50-fruit episode on one core.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import platform
import time
from collections.abc import Callable

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import uniform_scene
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import FastPlanEvaluator, Plan, execute_plan


def random_full_plan(robot: Robot, scene: Scene, rng: np.random.Generator) -> Plan:
    """Every reachable fruit once, to a random arm that reaches it, in random order per arm."""
    reach = robot.reach_matrix(scene.positions_m)
    seqs: list[list[int]] = [[] for _ in range(robot.num_arms)]
    for f in rng.permutation(scene.num_fruits):
        arms = np.flatnonzero(reach[f])
        if len(arms):
            seqs[int(rng.choice(arms))].append(int(f))
    return Plan.from_arm_sequences(robot, seqs)


def rate(fn: Callable[[], object], seconds: float, repeats: int) -> tuple[float, float]:
    """Best episodes per second of ``fn`` over ``repeats`` runs of about ``seconds`` each.

    Returns ``(wall, cpu)``: per wall-clock second, and per CPU second of this process
    (``time.process_time``, which does not count time spent waiting for a shared core).
    """
    fn()
    best_wall = best_cpu = 0.0
    for _ in range(repeats):
        count, batch = 0, 1
        w0, c0 = time.perf_counter(), time.process_time()
        while True:
            for _ in range(batch):
                fn()
            count += batch
            wall = time.perf_counter() - w0
            if wall >= seconds:
                break
            batch = min(batch * 2, 10_000)
        cpu = max(time.process_time() - c0, 1e-9)
        best_wall, best_cpu = max(best_wall, count / wall), max(best_cpu, count / cpu)
    return best_wall, best_cpu


def pin_one_core() -> str:
    """Pin this process to one CPU if the OS allows it; say which."""
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    return "not pinned (no sched_setaffinity)"


def cpu_model() -> str:
    """The CPU's model name (Linux), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main() -> None:
    """Run the benchmark and print a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="paper", help="built-in robot name or TOML path")
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--seconds", type=float, default=1.0, help="time per measurement")
    ap.add_argument("--repeats", type=int, default=3, help="measurements per figure (the best is kept)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    pinned = pin_one_core()
    robot = load_robot(args.robot)
    print(f"date: {_dt.datetime.now().astimezone().isoformat(timespec='seconds')}")
    print(f"machine: {platform.platform()}, {cpu_model()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}; {pinned}")
    print(f"robot: {robot.name} ({robot.num_arms} arms), {args.seconds:g} s per measurement, seed {args.seed}")
    print(f"best of {args.repeats}; 'wall' per wall-clock second, 'cpu' per CPU second of this process")
    head = (f"{'fruits':>6} {'makespan_s':>10} {'fast ep/s':>10} {'fast us/ep':>10} {'fast us/ep cpu':>14} "
            f"{'ref ep/s':>9} {'ref us/ep':>10} {'ref+trace us/ep':>15} {'fast/ref':>8}")
    print(head)
    for n in args.sizes:
        rng = np.random.default_rng(args.seed + n)
        scene = uniform_scene(robot, n, rng)
        plan = random_full_plan(robot, scene, rng)
        ev = FastPlanEvaluator(robot, scene)
        arrays = plan.to_arrays()
        makespan = ev.makespan_arrays(*arrays)
        ref = execute_plan(robot, scene, plan, record_trace=False).makespan_s
        assert abs(makespan - ref) <= 1e-9, (makespan, ref)
        fast, fast_cpu = rate(lambda: ev.makespan_arrays(*arrays), args.seconds, args.repeats)
        slow, _ = rate(lambda: execute_plan(robot, scene, plan, record_trace=False), args.seconds, args.repeats)
        traced, _ = rate(lambda: execute_plan(robot, scene, plan), args.seconds, 1)
        print(f"{n:>6} {makespan:>10.1f} {fast:>10.0f} {1e6 / fast:>10.1f} {1e6 / fast_cpu:>14.1f} {slow:>9.0f} "
              f"{1e6 / slow:>10.0f} {1e6 / traced:>15.0f} {fast / slow:>7.0f}x")


if __name__ == "__main__":
    main()
