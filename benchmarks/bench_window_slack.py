"""Where a run spends the time the height-window bound does not charge (issue 10, session 10).

Run:  python benchmarks/bench_window_slack.py [--scenes overlap:100:5100,overlap:100:3100] [--iters 6000]
          [--path-dtime 10]

Each scene is ``family:fruits:seed`` (``make_scene(paper_robot(), fruits, default_rng(seed), family)``;
5000 + n: bench_gap's held-out scene, 3000 + n: its tuning counterpart). Item 21 of
docs/lower_bound.md charges one height window (fruits within ``d_z`` of each other's height, whose
extend + grasp stages run one at a time): head + work + least gaps + tail, the gaps chosen by an
assignment. For the binding window and the best-known run (``best`` at ``MaxIterations(--iters)``,
planner seed 0) it prints

* the window's **own-order value**: the same charges along the run's order of the window's picks
  (first pick's head, work, the least gap of each consecutive pair, the last pick's tail), at
  least item 21's value (a path is one assignment);
* the run's **idle time in the window**: the makespan minus that value, split into before the
  first extension, between consecutive picks beyond their least gap, and after the last grasp
  beyond its tail; with the other group's picks made while the window was idle.

So makespan = item 21 + (own-order value - item 21: the order's cost) + idle (the window waits).
With ``--path-dtime D`` it also prints the window's least **path** (docs/lower_bound.md, session 10):
item 21's charges on a circuit through the window's picks and a depot instead of an assignment,
CP-SAT on one worker for ``D`` deterministic units (a valid bound: the run's window sequence is such
a path).
Everything stops on iterations: the same figures on every machine.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.cpsat_model import UNIT_S, Relaxation, floor_ms, height_windows, relaxation, window_heads
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.planners.window_bound import window_gaps_s, window_setup_value
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene


def window_path(rel: Relaxation, win: np.ndarray, heads: np.ndarray, dtime: float) -> tuple[float, str, list[int]]:
    """``(bound s, status, order)``: the least path through window ``win`` with item 21's charges (module docstring).

    ``order`` lists the window's picks (indices into ``win``) along the best path found (empty without one).
    """
    from ortools.sat.python import cp_model

    gap, n = window_gaps_s(rel, win), len(win)
    md = cp_model.CpModel()
    arcs: list[tuple[int, int, Any]] = []
    cost = []
    for j in range(n):
        for tail, head, value in ((n, j, heads[win[j]]), (j, n, rel.tail_s[win[j]])):
            lit = md.new_bool_var(f"d_{tail}_{head}")
            arcs.append((tail, head, lit))
            cost.append(floor_ms(float(value)) * lit)
        for i in range(n):
            if i != j and np.isfinite(gap[i, j]):
                lit = md.new_bool_var(f"a_{i}_{j}")
                arcs.append((i, j, lit))
                cost.append(floor_ms(float(gap[i, j])) * lit)
    md.add_circuit(arcs)
    md.minimize(sum(cost) + sum(floor_ms(float(d)) for d in rel.dur_s[win]))
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.max_deterministic_time = float(dtime)
    solver.parameters.linearization_level = 2
    status = solver.solve(md)
    order: list[int] = []
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        succ = {tail: head for tail, head, lit in arcs if solver.value(lit)}
        cur = succ[n]
        while cur != n:
            order.append(cur)
            cur = succ[cur]
    return solver.best_objective_bound * UNIT_S, solver.status_name(status), order


def window_path_bound(rel: Relaxation, win: np.ndarray, heads: np.ndarray, dtime: float) -> tuple[float, str]:
    """``(bound s, status)``: the least path through window ``win`` with item 21's charges (module docstring)."""
    bound, status, _order = window_path(rel, win, heads, dtime)
    return bound, status


def binding_window(rel: Relaxation) -> tuple[np.ndarray, float, np.ndarray]:
    """``(window, item 21's value s, heads)``: the height window of largest window setup value (item 21)."""
    heads = window_heads(rel)
    wins = [w for w in height_windows(rel) if len(w) > 1]
    values = [window_setup_value(rel, w, heads) for w in wins]
    k = int(np.argmax(values))
    return wins[k], float(values[k]), heads


def window_slack(rel: Relaxation, robot: Any, result: Any) -> dict[str, Any]:  # noqa: ANN401 - a Robot, a Result
    """Item 21's binding window against one run (module docstring); seconds."""
    win, value, heads = binding_window(rel)
    gap = window_gaps_s(rel, win)
    local = {int(rel.fruits[i]): k for k, i in enumerate(win)}
    picks = [a for a in result.trace.attempts if int(a.fruit_id) in local]
    ext = {id(a): a.grasp_end_s - robot.t_grasp_s - float(rel.ext_s[win[local[int(a.fruit_id)]]]) for a in picks}
    picks.sort(key=lambda a: ext[id(a)])
    ks = [local[int(a.fruit_id)] for a in picks]
    own = float(heads[win[ks[0]]] + rel.dur_s[win].sum() + rel.tail_s[win[ks[-1]]]
                + sum(gap[i, j] for i, j in zip(ks, ks[1:], strict=False)))
    between = sum(ext[id(b)] - a.grasp_end_s - gap[i, j]
                  for a, b, i, j in zip(picks, picks[1:], ks, ks[1:], strict=False))
    z = rel.pos[win, 2]
    return {"win": win, "fruits": float(len(win)), "z_lo": float(z.min()), "z_hi": float(z.max()), "item21": value,
            "own": own, "before": ext[id(picks[0])] - float(heads[win[ks[0]]]), "between": float(between),
            "after": float(result.makespan_s - picks[-1].grasp_end_s - rel.tail_s[win[ks[-1]]]),
            "makespan": float(result.makespan_s), "outside": float(len(result.trace.attempts) - len(picks))}


def main() -> None:
    """Print one markdown row per scene."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="overlap:100:5100,overlap:100:3100")
    ap.add_argument("--iters", type=int, default=6000)
    ap.add_argument("--path-dtime", type=float, default=0.0, help="deterministic units of the window path (0: off)")
    args = ap.parse_args()
    warm_up()
    robot = paper_robot()
    print(f"machine: {machine_line()}\n")
    print("| scene | window fruits (z m) | item 21 s | best-known s | own-order value s | idle before / between / "
          "after s | picks outside the window |")
    print("|---|---|---|---|---|---|---|")
    paths: list[str] = []
    for spec in [s for s in args.scenes.split(",") if s]:
        kind, n, seed = spec.split(":")
        scene = make_scene(robot, int(n), np.random.default_rng(int(seed)), kind)
        rel = relaxation(PlanningState.from_scene(robot, scene))
        out = get_planner("best").solve(robot, scene, seed=0, stop=MaxIterations(args.iters))
        w = window_slack(rel, robot, out.result)
        if args.path_dtime > 0:
            bound, status = window_path_bound(rel, w["win"], window_heads(rel), args.path_dtime)
            paths.append(f"{spec}: the binding window's least path {bound:.2f} s ({status})")
        print(f"| {spec} | {w['fruits']:.0f} ({w['z_lo']:.2f}-{w['z_hi']:.2f}) | {w['item21']:.2f} | {w['makespan']:.2f} "
              f"| {w['own']:.2f} | {w['before']:.2f} / {w['between']:.2f} / {w['after']:.2f} | {w['outside']:.0f} |",
              flush=True)
    print("\n" + "\n".join(paths))


if __name__ == "__main__":
    main()
