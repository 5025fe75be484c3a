"""Where one online-session decision spends its CPU: each step of ``OnlineSession.next``, timed.

Run:  python benchmarks/profile_session.py [--planner greedy] [--sizes 50 100 200]

Plays three seeded dynamic scenes per size in process (the scenes of bench_service.py) with
CPU timers (``time.thread_time``) wrapped around the session's steps: the turn, the planner
wrapper and its compiled kernel, the commit (trace recording and timed targets), and prints
each step's median and p99 per call (ms). Steps nest: ``next`` contains the others. A
profile, not a benchmark of record: the wrappers add a few microseconds each.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_service import scene_for  # noqa: E402

from harvestplan.online import session as online_session  # noqa: E402
from harvestplan.online import stepper  # noqa: E402
from harvestplan.online.robot import LocalClient, play  # noqa: E402
from harvestplan.online.session import OnlineSession  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.sim import state as ks  # noqa: E402

TIMES: dict[str, list[float]] = {}


def timed(owner: Any, name: str, label: str) -> None:  # noqa: ANN401
    """Wrap ``owner.name`` so each call's CPU time goes to ``TIMES[label]``."""
    fn = getattr(owner, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:  # noqa: ANN401
        c0 = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            TIMES.setdefault(label, []).append(time.thread_time() - c0)

    setattr(owner, name, wrapper)


def instrument(planner: str) -> None:
    """Timers on the session's steps and on every compiled kernel called through ``ks.call``."""
    from harvestplan.planners.registry import get_planner

    timed(OnlineSession, "next", "next (all)")
    timed(OnlineSession, "_turn", "  turn")
    timed(stepper.Stepper, "decide", "  stepper (mask + planner)")
    timed(type(get_planner(planner)), "decide", "    planner.decide")
    timed(OnlineSession, "_commit", "  commit (trace + targets)")
    timed(online_session, "assignment_targets", "    timed targets")
    call = ks.call

    def kernel_call(kernel: Any, s: Any, *args: Any) -> Any:  # noqa: ANN401
        c0 = time.thread_time()
        try:
            return call(kernel, s, *args)
        finally:
            TIMES.setdefault(f"      kernel {kernel.__name__}", []).append(time.thread_time() - c0)

    ks.call = kernel_call  # every caller goes through the module attribute (``ks.call``)


def main() -> None:
    """Play the scenes and print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--planner", default="greedy")
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    args = ap.parse_args()
    robot = paper_robot()
    play(LocalClient(OnlineSession(robot, args.planner)), robot, scene_for(robot, 15, 999))  # compile, load
    instrument(args.planner)
    for n in args.sizes:
        TIMES.clear()
        for r in range(3):
            play(LocalClient(OnlineSession(robot, args.planner, seed=r, max_fruits=n)), robot,
                 scene_for(robot, n, 10 * n + r))
        print(f"\n{args.planner}, {n} fruits: CPU per call (ms)\n\n| step | calls | p50 | p99 |\n|---|---|---|---|")
        for label, xs in TIMES.items():
            a = np.array(xs) * 1e3
            print(f"| {label} | {a.size} | {np.percentile(a, 50):.3f} | {np.percentile(a, 99):.3f} |")


if __name__ == "__main__":
    main()
