"""How far from optimal: exact's reach, best-known / optimum, best-known / lower bound, best / greedy.

Run:  python benchmarks/bench_gap.py [--families uniform,clumps,overlap] [--seed0 5000]
          [--exact-sizes 8,10,12,14] [--exact-s 60] [--long-sizes 25,50,100] [--long-s 60]
          [--long-iters N] [--lb-s 10] [--lb-dtime D] [--lb-model arms|windows] [--lb-routes D]
          [--scale-sizes 100,200] [--scale-iters 100:N,overlap:200:M] [--bound-sizes 25,50,100]
          [--json out.json]

Held-out scenes: seeds ``seed0 + size`` of each family (tuning used seeds 1001-1003 and
3000 + size; nothing was tuned on these). Four sections, each printed as a markdown table:

1. ``exact`` with ``MaxRuntime(--exact-s)``: solved or not, time, nodes; where it proves the
   optimum, ``best`` at its default stop (4 s) over the optimum (goal: <= 1.01 on average at
   8-12 fruits), and the optimum over the root lower bound (how loose the bound is);
2. ``best`` with ``MaxRuntime(--long-s)``, or ``MaxIterations(--long-iters)`` when given (the
   long-budget best-known reference; iterations make it the same on every machine), over the
   proven lower bound (max of CP-SAT's bound and the analytic bounds; CP-SAT runs ``--lb-s``
   s, or ``--lb-dtime`` deterministic units on one worker when given, or the analytic root
   bound alone with ``--lb-s 0``; ``--lb-routes D`` maxes in the routing relaxation, model
   ``"routes"``, at ``D`` deterministic units; goal: <= 1.05 at 25,
   <= 1.08 at 50 and 100);
3. ``best`` and ``lns`` at their default stops (4 s, 2 s) over greedy (goal: best <= 0.95); with
   ``--scale-iters`` ``best`` at ``MaxIterations`` per size instead (what 4 s buy on a quiet core:
   the same on every machine) and no ``lns``;
4. (``--bound-sizes``) the analytic root bound and the CP-SAT bound alone (no search).
Timings depend on the machine and its load; the ratios are what to compare.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.cpsat import lower_bound, solve_relaxation
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations, MaxRuntime
from harvestplan.planners.warmup import warm_up
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def _scene(robot, kind: str, n: int, seed0: int):  # noqa: ANN001, ANN202
    return make_scene(robot, n, np.random.default_rng(seed0 + n), kind)


LB_MODEL = ["arms"]  # the CP-SAT model of the bound (--lb-model; "windows" adds the window chains)
LB_ROUTES = [0.0]  # deterministic time of the routing relaxation maxed into the bound (--lb-routes; 0: none)


def _bound(robot, sc, lb_s: float, lb_dtime: float | None) -> float:  # noqa: ANN001
    """The proven root bound: CP-SAT for ``lb_s`` s, or ``lb_dtime`` deterministic units on one worker.

    ``lb_s = 0`` and no ``lb_dtime``: the analytic root bound alone (milliseconds; no CP-SAT). With
    ``--lb-routes D`` also the routing relaxation (model "routes", ``D`` units, one worker), maxed in.
    """
    state = PlanningState.from_scene(robot, sc)
    routes = 0.0
    if LB_ROUTES[0] > 0:
        routes = solve_relaxation(state, None, 1, 0, model="routes", deterministic_time=LB_ROUTES[0]).lower_bound_s
    if lb_dtime is None and lb_s <= 0:
        from harvestplan.planners.exact import root_bound

        return max(routes, root_bound(state))
    if lb_dtime is None:
        return max(routes, lower_bound(robot, sc, time_limit_s=lb_s, model=LB_MODEL[0]).lower_bound_s)
    return max(routes, solve_relaxation(state, None, 1, 0, model=LB_MODEL[0], deterministic_time=lb_dtime).lower_bound_s)


def exact_section(robot, families, sizes, limit_s: float, seed0: int, lb_s: float,  # noqa: ANN001
                  lb_dtime: float | None) -> list[dict]:
    """Section 1: exact's reach, best / optimum and optimum / root bound."""
    rows = []
    print(f"\n### exact within {limit_s:g} s\n\n| family | fruits | solved | time s | nodes | optimum s | best (4 s) s | "
          "best / optimum | lower bound s | optimum / LB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            t0 = time.perf_counter()
            ex = get_planner("exact").solve(robot, sc, seed=0, stop=MaxRuntime(limit_s))
            took = time.perf_counter() - t0
            best = get_planner("best").solve(robot, sc, seed=0).result.makespan_s
            opt = ex.info.get("optimum_s")
            root = _bound(robot, sc, lb_s, lb_dtime)
            row = {"family": kind, "fruits": n, "solved": bool(ex.info["optimal"]), "time_s": took,
                   "nodes": ex.info["nodes"], "optimum_s": opt, "bound_s": ex.lower_bound_s, "best_s": best,
                   "ratio": None if opt is None else best / opt, "root_lb_s": root,
                   "opt_over_lb": None if opt is None else opt / root}
            rows.append(row)
            print(f"| {kind} | {n} | {'yes' if opt is not None else 'no'} | {took:.1f} | {row['nodes']} | "
                  f"{opt if opt is None else round(opt, 2)} | {best:.2f} | "
                  f"{'-' if opt is None else f'{best / opt:.4f}'} | {root:.2f} | "
                  f"{'-' if opt is None else f'{opt / root:.3f}'} |", flush=True)
    return rows


def long_section(robot, families, sizes, long_s: float, lb_s: float, seed0: int, long_iters: int,  # noqa: ANN001
                 lb_dtime: float | None) -> list[dict]:
    """Section 2: the long-budget best-known plan over the proven bound."""
    rows = []
    budget = f"{long_iters} iterations" if long_iters else f"{long_s:g} s"
    cp = f"{lb_s:g} s" if lb_dtime is None else f"deterministic time {lb_dtime:g}, 1 worker"
    print(f"\n### best ({budget}) over the lower bound (CP-SAT {cp})\n")
    print("| family | fruits | greedy s | best-known s | lower bound s | best-known / LB |")
    print("|---|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            greedy = get_planner("greedy").solve(robot, sc, seed=0).result.makespan_s
            stop = MaxIterations(long_iters) if long_iters else MaxRuntime(long_s)
            best = get_planner("best").solve(robot, sc, seed=0, stop=stop).result.makespan_s
            lb = _bound(robot, sc, lb_s, lb_dtime)
            rows.append({"family": kind, "fruits": n, "greedy_s": greedy, "best_s": best, "lb_s": lb, "ratio": best / lb})
            print(f"| {kind} | {n} | {greedy:.1f} | {best:.1f} | {lb:.1f} | {best / lb:.3f} |", flush=True)
    return rows


def scale_section(robot, families, sizes, seed0: int, scale_iters: dict[str, int] | None = None) -> list[dict]:  # noqa: ANN001
    """Section 3: best and lns at their default stops over greedy.

    With ``scale_iters`` (``"family:fruits"`` or ``"fruits"`` -> iterations) ``best`` stops on that many
    iterations instead of its 4 s (what 4 s buy on a quiet core, docs/benchmarks.md), and ``lns`` is left out.
    """
    rows = []
    scale_iters = scale_iters or {}
    print("\n### default stops over greedy\n\n| family | fruits | greedy s | lns (2 s) / greedy | best (4 s, or the "
          "iterations) / greedy | iterations lns / best |")
    print("|---|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            greedy = get_planner("greedy").solve(robot, sc, seed=0).result.makespan_s
            its = scale_iters.get(f"{kind}:{n}", scale_iters.get(str(n)))
            lns = None if its else get_planner("lns").solve(robot, sc, seed=0)
            best = get_planner("best").solve(robot, sc, seed=0, stop=MaxIterations(its) if its else None)
            ratios = (math.nan if lns is None else lns.result.makespan_s / greedy), best.result.makespan_s / greedy
            iters = (0 if lns is None else lns.info["moves"] // 100), best.info["moves"] // 100  # a batch: 100 moves
            rows.append({"family": kind, "fruits": n, "greedy_s": greedy, "lns_ratio": ratios[0],
                         "best_ratio": ratios[1], "lns_iterations": iters[0], "best_iterations": iters[1]})
            print(f"| {kind} | {n} | {greedy:.1f} | {ratios[0]:.4f} | {ratios[1]:.4f} | {iters[0]} / {iters[1]} |",
                  flush=True)
    return rows


def bounds_section(robot, families, sizes, seed0: int, lb_s: float, lb_dtime: float | None) -> list[dict]:  # noqa: ANN001
    """Section 4: the analytic root bound (milliseconds, docs/lower_bound.md) and the CP-SAT bound per scene."""
    from harvestplan.planners.exact import root_bound

    rows = []
    print("\n### lower bounds\n\n| family | fruits | greedy s | analytic root bound s | CP-SAT bound s |")
    print("|---|---|---|---|---|")
    for kind in families:
        for n in sizes:
            sc = _scene(robot, kind, n, seed0)
            greedy = get_planner("greedy").solve(robot, sc, seed=0).result.makespan_s
            root = root_bound(PlanningState.from_scene(robot, sc))
            lb = _bound(robot, sc, lb_s, lb_dtime)
            rows.append({"family": kind, "fruits": n, "greedy_s": greedy, "root_s": root, "lb_s": lb})
            print(f"| {kind} | {n} | {greedy:.1f} | {root:.1f} | {lb:.1f} |", flush=True)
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
    ap.add_argument("--long-iters", type=int, default=0, help="best-known with MaxIterations (0: --long-s)")
    ap.add_argument("--lb-s", type=float, default=10.0)
    ap.add_argument("--lb-dtime", type=float, default=None, help="CP-SAT deterministic time (1 worker)")
    ap.add_argument("--lb-model", default="arms", help="CP-SAT model of the bound: arms or windows (window chains)")
    ap.add_argument("--lb-routes", type=float, default=0.0,
                    help="also the routing relaxation (model routes) for this deterministic time, maxed in (0: off)")
    ap.add_argument("--scale-sizes", default="100,200")
    ap.add_argument("--scale-iters", default="",
                    help="best in section 3 stops on iterations, per size or family and size: 100:2600,overlap:200:900")
    ap.add_argument("--bound-sizes", default="", help="sizes of the lower-bound section (analytic and CP-SAT)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    LB_MODEL[0] = args.lb_model
    LB_ROUTES[0] = args.lb_routes
    robot = paper_robot()
    families = [f for f in args.families.split(",") if f]
    warm_up()
    print(f"machine: {machine_line()}")
    out = {"machine": machine_line(), "args": vars(args)}
    out["exact"] = exact_section(robot, families, _ints(args.exact_sizes), args.exact_s, args.seed0, args.lb_s,
                                 args.lb_dtime)
    solved = [r["ratio"] for r in out["exact"] if r["ratio"] is not None and 8 <= r["fruits"] <= 12]
    if solved:
        print(f"\nbest / optimum at 8-12 fruits: mean {np.mean(solved):.4f} over {len(solved)} scenes (goal <= 1.01)")
        loose = [r["opt_over_lb"] for r in out["exact"] if r["opt_over_lb"] is not None]
        print(f"optimum / lower bound where solved: mean {np.mean(loose):.3f} over {len(loose)} scenes")
    out["bounds"] = bounds_section(robot, families, _ints(args.bound_sizes), args.seed0, args.lb_s, args.lb_dtime)
    scale_iters = {t.rsplit(":", 1)[0]: int(t.rsplit(":", 1)[1]) for t in args.scale_iters.split(",") if t}
    out["scale"] = scale_section(robot, families, _ints(args.scale_sizes), args.seed0, scale_iters)
    out["long"] = long_section(robot, families, _ints(args.long_sizes), args.long_s, args.lb_s, args.seed0,
                               args.long_iters, args.lb_dtime)
    for n in _ints(args.long_sizes):
        ratios = [r["ratio"] for r in out["long"] if r["fruits"] == n]
        print(f"best-known / LB at {n} fruits: mean {np.mean(ratios):.3f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
