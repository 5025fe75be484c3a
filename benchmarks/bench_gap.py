"""How far from optimal: exact's reach, best-known / optimum, best-known / lower bound, best / greedy.

Run:  python benchmarks/bench_gap.py [--families uniform,clumps,overlap] [--seed0 5000]
          [--exact-sizes 8,10,12,14] [--exact-s 60] [--long-sizes 25,50,100] [--long-s 60]
          [--lb-s 10] [--scale-sizes 100,200] [--json out.json]

Held-out scenes: seeds ``seed0 + size`` of each family (tuning used seeds 1001-1003 and
3000 + size; nothing was tuned on these). Four sections, each printed as a markdown table:

1. ``exact`` with ``MaxRuntime(--exact-s)``: solved or not, time, nodes; where it proves the
   optimum, ``best`` at its default stop (4 s) over the optimum (goal: <= 1.01 on average at
   8-12 fruits);
2. ``best`` with ``MaxRuntime(--long-s)`` (the long-budget best-known reference) over the
   proven lower bound (max of CP-SAT's bound after ``--lb-s`` s and the analytic bounds;
   goal: <= 1.05 at 25, <= 1.08 at 50 and 100);
3. ``best`` and ``lns`` at their default stops (4 s, 2 s) over greedy (goal: best <= 0.95).
Timings depend on the machine and its load; the ratios are what to compare.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.cpsat import lower_bound
from harvestplan.planners.registry import get_planner
from harvestplan.planners.stop import MaxRuntime
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def _scene(robot, kind: str, n: int, seed0: int):  # noqa: ANN001, ANN202
    return make_scene(robot, n, np.random.default_rng(seed0 + n), kind)


def exact_section(robot, families, sizes, limit_s: float, seed0: int) -> list[dict]:  # noqa: ANN001
    """Section 1: exact's reach and best / optimum."""
    rows = []
    print(f"\n### exact within {limit_s:g} s\n\n| family | fruits | solved | time s | nodes | optimum s | best (4 s) s | best / optimum |")
    print("|---|---|---|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            t0 = time.perf_counter()
            ex = get_planner("exact").solve(robot, sc, seed=0, stop=MaxRuntime(limit_s))
            took = time.perf_counter() - t0
            best = get_planner("best").solve(robot, sc, seed=0).result.makespan_s
            opt = ex.info.get("optimum_s")
            row = {"family": kind, "fruits": n, "solved": bool(ex.info["optimal"]), "time_s": took,
                   "nodes": ex.info["nodes"], "optimum_s": opt, "bound_s": ex.lower_bound_s, "best_s": best,
                   "ratio": None if opt is None else best / opt}
            rows.append(row)
            print(f"| {kind} | {n} | {'yes' if opt is not None else 'no'} | {took:.1f} | {row['nodes']} | "
                  f"{opt if opt is None else round(opt, 2)} | {best:.2f} | "
                  f"{'-' if opt is None else f'{best / opt:.4f}'} |", flush=True)
    return rows


def long_section(robot, families, sizes, long_s: float, lb_s: float, seed0: int) -> list[dict]:  # noqa: ANN001
    """Section 2: the long-budget best-known plan over the proven bound."""
    rows = []
    print(f"\n### best ({long_s:g} s) over the lower bound (CP-SAT {lb_s:g} s)\n")
    print("| family | fruits | greedy s | best-known s | lower bound s | best-known / LB |")
    print("|---|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            greedy = get_planner("greedy").solve(robot, sc, seed=0).result.makespan_s
            best = get_planner("best").solve(robot, sc, seed=0, stop=MaxRuntime(long_s)).result.makespan_s
            lb = lower_bound(robot, sc, time_limit_s=lb_s).lower_bound_s
            rows.append({"family": kind, "fruits": n, "greedy_s": greedy, "best_s": best, "lb_s": lb, "ratio": best / lb})
            print(f"| {kind} | {n} | {greedy:.1f} | {best:.1f} | {lb:.1f} | {best / lb:.3f} |", flush=True)
    return rows


def scale_section(robot, families, sizes, seed0: int) -> list[dict]:  # noqa: ANN001
    """Section 3: best and lns at their default stops over greedy."""
    rows = []
    print("\n### default stops over greedy\n\n| family | fruits | greedy s | lns (2 s) / greedy | best (4 s) / greedy |")
    print("|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            greedy = get_planner("greedy").solve(robot, sc, seed=0).result.makespan_s
            lns = get_planner("lns").solve(robot, sc, seed=0).result.makespan_s
            best = get_planner("best").solve(robot, sc, seed=0).result.makespan_s
            rows.append({"family": kind, "fruits": n, "greedy_s": greedy, "lns_ratio": lns / greedy,
                         "best_ratio": best / greedy})
            print(f"| {kind} | {n} | {greedy:.1f} | {lns / greedy:.3f} | {best / greedy:.3f} |", flush=True)
    return rows


def _ints(text: str) -> list[int]:
    return [int(t) for t in text.split(",") if t]


def main() -> None:
    """Print the tables (and write them as JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="uniform,clumps,overlap")
    ap.add_argument("--seed0", type=int, default=5000)
    ap.add_argument("--exact-sizes", default="8,10,12,14")
    ap.add_argument("--exact-s", type=float, default=60.0)
    ap.add_argument("--long-sizes", default="25,50,100")
    ap.add_argument("--long-s", type=float, default=60.0)
    ap.add_argument("--lb-s", type=float, default=10.0)
    ap.add_argument("--scale-sizes", default="100,200")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    robot = paper_robot()
    families = [f for f in args.families.split(",") if f]
    warm_up()
    print(f"machine: {machine_line()}")
    out = {"machine": machine_line(), "args": vars(args)}
    out["exact"] = exact_section(robot, families, _ints(args.exact_sizes), args.exact_s, args.seed0)
    solved = [r["ratio"] for r in out["exact"] if r["ratio"] is not None and 8 <= r["fruits"] <= 12]
    if solved:
        print(f"\nbest / optimum at 8-12 fruits: mean {np.mean(solved):.4f} over {len(solved)} scenes (goal <= 1.01)")
    out["scale"] = scale_section(robot, families, _ints(args.scale_sizes), args.seed0)
    out["long"] = long_section(robot, families, _ints(args.long_sizes), args.long_s, args.lb_s, args.seed0)
    for n in _ints(args.long_sizes):
        ratios = [r["ratio"] for r in out["long"] if r["fruits"] == n]
        print(f"best-known / LB at {n} fruits: mean {np.mean(ratios):.3f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
