"""Ways to raise the proven bound, measured before building them (issue 10, session 8).

Run:  python benchmarks/bench_bound_options.py [--sizes 25,50,100] [--families uniform,clumps,overlap]
          [--seed0 5000] [--chunks 1,10,50] [--tree-sizes 25,50] [--routes-dtime 20]

For each scene (``make_scene(paper_robot(), n, default_rng(seed0 + n), family)``, the scenes of
benchmarks/bench_gap.py) it prints:

* the analytic root bound (``exact.root_bound``: docs/lower_bound.md items 9, 10, 17, 20-22);
* **the branch and bound's own bound**: ``exact``'s node bound at the root and the smallest bound
  of the unexplored tree (``info["tree_bound_s"]``) after ``--chunks`` chunks of 20000 nodes
  (iteration stops: the same on every machine); it could replace the root bound only where it
  is higher;
* **the ceiling of energetic reasoning over height windows**: per window (one machine, item 14),
  any bound from heads, work and tails alone (energetic reasoning, or any one-machine schedule
  without setups) is at most ``max head + sum of D + max tail`` (the makespan of any order
  started at the latest head); the largest over the windows, against the window setup bound
  (item 21, which also charges the gaps) and the root bound;
* **the routing relaxation** (``solve_relaxation(..., model="routes")``, item 25, one worker,
  ``--routes-dtime`` deterministic units): its proven bound, CP-SAT's status and the CPU seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.cpsat import solve_relaxation
from harvestplan.planners.cpsat_model import height_windows, jackson_window_bound, relaxation, window_heads
from harvestplan.planners.exact import ExactPlanner, root_bound
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.planners.window_bound import window_setup_value
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def energetic_ceiling(state: PlanningState) -> tuple[float, float, float]:
    """``(Jackson, window setup, ceiling)``: the largest over the height windows of each (module docstring)."""
    rel = relaxation(state)
    heads = window_heads(rel)
    windows = [w for w in height_windows(rel) if len(w) > 1]
    if not windows:
        return 0.0, 0.0, 0.0
    ceiling = max(float(heads[w].max() + rel.dur_s[w].sum() + rel.tail_s[w].max()) for w in windows)
    setups = max(window_setup_value(rel, w, heads) for w in windows)
    return jackson_window_bound(rel), setups, ceiling


def tree_bounds(state: PlanningState, chunks: list[int]) -> list[tuple[int, float]]:
    """``(nodes, tree bound)`` of ``exact`` after each number of chunks (each run from the start)."""
    out = []
    for c in chunks:
        _plan, info = ExactPlanner().plan_state(state, np.random.default_rng(0), MaxIterations(c))
        out.append((int(info["nodes"]), float(info["tree_bound_s"])))
        if info["optimal"]:
            break
    return out


def node_root_bound(state: PlanningState) -> float:
    """``exact``'s node bound at the root (docs/lower_bound.md, the exact planner's node bound)."""
    from harvestplan.planners import exact_search as xs
    from harvestplan.planners.beam_arcs import beam_hops

    root = state.kernel
    w, tail = xs.fruit_times(root.pos, root.rp)
    return float(xs.node_bound(root, w, tail, beam_hops(np.asarray(root.pos), np.asarray(root.reach), state.robot)))


def main() -> None:
    """Print the two tables (markdown)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="25,50,100")
    ap.add_argument("--tree-sizes", default="25,50", help="sizes that also get the branch and bound's tree bound")
    ap.add_argument("--families", default="uniform,clumps,overlap")
    ap.add_argument("--seed0", type=int, default=5000)
    ap.add_argument("--chunks", default="1,10,50", help="chunks of 20000 nodes (iteration stops)")
    ap.add_argument("--routes-dtime", type=float, default=20.0, help="CP-SAT deterministic time of the routes model")
    args = ap.parse_args()
    warm_up()
    robot = paper_robot()
    chunks = [int(c) for c in args.chunks.split(",")]
    tree_sizes = {int(n) for n in args.tree_sizes.split(",") if n}
    print(f"machine: {machine_line()}\n")
    print("| family | fruits | root bound s | node bound at root s | tree bound s (nodes) | Jackson s | "
          "window setup s | energetic ceiling s | routes bound s (status, CPU s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in (int(s) for s in args.sizes.split(",")):
        for kind in args.families.split(","):
            st = PlanningState.from_scene(robot, make_scene(robot, n, np.random.default_rng(args.seed0 + n), kind))
            trees = "; ".join(f"{b:.2f} ({k})" for k, b in tree_bounds(st, chunks)) if n in tree_sizes else "-"
            jackson, setups, ceiling = energetic_ceiling(st)
            t0 = time.process_time()
            routes = solve_relaxation(st, None, 1, 0, model="routes", deterministic_time=args.routes_dtime)
            cpu = time.process_time() - t0
            print(f"| {kind} | {n} | {root_bound(st):.2f} | {node_root_bound(st):.2f} | {trees} | {jackson:.2f} | "
                  f"{setups:.2f} | {ceiling:.2f} | {routes.lower_bound_s:.2f} ({routes.status}, {cpu:.1f}) |", flush=True)


if __name__ == "__main__":
    main()
