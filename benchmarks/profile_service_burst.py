"""CPU of the service's handlers in a 20-robot start burst, without gRPC: per Detect, first and second Next.

Run:  python benchmarks/profile_service_burst.py [--planner greedy|ppo] [--robots 20]

Creates ``--robots`` sessions on a :class:`~harvestplan.service.server.PlannerService` over a
file journal (as ``serve`` does, warmed up first), then replays what the robots send when they
start together: each one's first Detect (the fruits visible at time 0 of its 50-fruit scene,
bench_service.py's), then a Next per group. Prints the handler's CPU time
(``time.thread_time``) per event kind: what the server's interpreter must do for the burst
besides gRPC's own share. A profile, not a benchmark of record (no network, one thread).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_service import scene_for  # noqa: E402

from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.service.journal import Journal  # noqa: E402
from harvestplan.service.proto import harvestplan_pb2 as pb  # noqa: E402
from harvestplan.service.server import PlannerService  # noqa: E402


class _Context:
    """Stands in for gRPC's servicer context: an abort is an error here."""

    def abort(self, code: object, message: str) -> None:
        raise RuntimeError(f"{code}: {message}")


def burst(svc: PlannerService, planner: str, robots: int, prefix: str) -> dict[str, list[float]]:
    """One start burst on fresh sessions; CPU seconds per event, by kind."""
    ctx, robot, sids, cpu = _Context(), paper_robot(), [], {"detect": [], "next (first)": [], "next (second)": []}
    for i in range(robots):
        sid = f"{prefix}-{i}"
        svc.CreateSession(pb.CreateSessionRequest(session_id=sid, planner=planner, seed=500 + i), ctx)
        sc = scene_for(robot, 50, 500 + i)
        sids.append((sid, sc.positions_m[sc.appear_time_s <= 0]))
    for sid, pts in sids:
        req = pb.DetectRequest(session_id=sid, seq=1, positions=[pb.Point(x=x, y=y, z=z) for x, y, z in pts])
        c0 = time.thread_time()
        svc.Detect(req, ctx)
        cpu["detect"].append(time.thread_time() - c0)
    for g, kind in ((0, "next (first)"), (1, "next (second)")):
        for sid, _ in sids:
            c0 = time.thread_time()
            svc.Next(pb.NextRequest(session_id=sid, seq=2 + g, group=g, time_s=0.0), ctx)
            cpu[kind].append(time.thread_time() - c0)
    return cpu


def main() -> None:
    """Warm up, one burst to settle, then a measured one; print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--planner", default="greedy")
    ap.add_argument("--robots", type=int, default=20)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        svc = PlannerService(Journal(Path(tmp) / "burst.sqlite"))
        svc.warm([args.planner])
        burst(svc, args.planner, args.robots, "settle")
        cpu = burst(svc, args.planner, args.robots, "burst")
        svc.journal.close()
    print(f"{args.planner}, {args.robots} robots, handler CPU per event (ms):\n")
    print("| event | count | p50 | max | sum |\n|---|---|---|---|---|")
    for kind, xs in cpu.items():
        a = np.array(xs) * 1e3
        print(f"| {kind} | {a.size} | {np.median(a):.3f} | {a.max():.3f} | {a.sum():.1f} |")


if __name__ == "__main__":
    main()
