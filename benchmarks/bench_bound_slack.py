"""Where the proven bound is slack: which term binds, and what a run spends beyond it (issue 10, session 9).

Run:  python benchmarks/bench_bound_slack.py [--scenes uniform:25:5025,uniform:25:3025,uniform:50:3050]
          [--iters 6000] [--routes-dtime 20] [--timed 20] [--arm-routes 20] [--search 5]

Each scene is ``family:fruits:seed`` (``make_scene(paper_robot(), fruits, default_rng(seed), family)``:
seed 5000 + n is bench_gap's held-out scene, 3000 + n its tuning counterpart). For each it prints

* every term of the proven bound (docs/lower_bound.md items 9, 10, 17/20, 21, 22 and the routes
  relaxation of item 25, CP-SAT on one worker at ``--routes-dtime`` deterministic units);
* the best-known plan (``best`` at ``MaxIterations(--iters)``, planner seed 0) and, per group, its
  **own routes' value** (item 25's cost of the group's actual picks in their actual order: release,
  first-pick setup, extend + grasp, the beam gaps of item 19, the last tail) against the group's
  last placement and the makespan;
* the run's **slack against item 25**, per group: what the first pick and each consecutive pair
  took beyond their charge (first setup, beam gap), split into the wait before the approach by the
  kernel's wait cause and the approach itself; and the group's end slack (makespan minus its
  last placement);
* the **second-order value** of a group's route (``planners/arm_rests.second_order_route_s``): item 19's gap
  charged with the other arm's actual rest x (its last pick, moved only by the pushes of the
  sibling's picks since), the arms chosen by dynamic programming along the route; at most the
  group's last placement in every run (2-arm groups), so a routes model with these costs would
  be a valid bound, and ``--search P`` passes of a relocate descent on it from the routes
  optimum give an upper estimate of what such a model could prove;
* the routes optimum's own orders, arms chosen by ``orders_to_plan``, simulated;
* with ``--timed D``: a trial (not in the package) of the routes model with times added, an
  extension start ``S_f`` per fruit, ``S_j >= S_i + D_i + beam gap`` on each chosen arc (item
  20(c)), ``S_j >= release + first-pick setup`` on a depot arc, ``C >= S_f + D_f + T_f``, and the
  vertical interference of items 6-7 on ``[S_f, S_f + D_f)`` (item 14), solved for ``D`` units;
* with ``--arm-routes D``: a trial of the routes model plus one circuit per arm, each pick's gap a
  variable at least its beam arc's gap and its arm arc's unshortened x travel (items 5, 12-13).

Everything stops on iterations or deterministic time: the same figures on every machine.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from typing import Any

import numpy as np

from harvestplan.experiments.speed import machine_line
from harvestplan.planners.arm_rests import second_order_route_s
from harvestplan.planners.beam_arcs import pair_gap_s
from harvestplan.planners.cpsat import orders_to_plan, solve_relaxation
from harvestplan.planners.cpsat_arms import _unshortened
from harvestplan.planners.cpsat_model import (
    UNIT_S,
    Z_EPS_M,
    Relaxation,
    analytic_bound,
    floor_ms,
    height_windows,
    jackson_window_bound,
    relaxation,
    setup_load_bound,
    window_heads,
)
from harvestplan.planners.cpsat_routes import RoutesModel
from harvestplan.planners.registry import get_planner
from harvestplan.planners.root_bounds import exclusive_chain_bound
from harvestplan.planners.state import PlanningState, plan_from_arrays
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.warmup import warm_up
from harvestplan.planners.window_bound import window_setup_bound
from harvestplan.robot.io import paper_robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.generators import make_scene
from harvestplan.sim.plan import execute_plan


class TimedRoutes(RoutesModel):
    """The routes model with extension starts and vertical interference (the ``--timed`` trial, module docstring)."""

    def __init__(self, rel: Relaxation, lower_s: float, arms: bool = False) -> None:
        super().__init__(rel, lower_s)
        md, horizon = self.model, self._horizon()
        dur = [floor_ms(float(d)) for d in rel.dur_s]
        self.start = [md.new_int_var(0, horizon, f"S_{i}") for i in range(len(rel.fruits))]
        for i, s in enumerate(self.start):
            md.add(self.makespan >= s + dur[i] + floor_ms(float(rel.tail_s[i])))
        present: dict[tuple[int, int], Any] = {}
        for g, arcs in enumerate(self.arcs):
            for (i, j), lit in arcs.items():
                if j < 0:
                    continue
                least = rel.release_s[g] + rel.first_s[g, j] if i < 0 else None
                if least is not None:
                    md.add(self.start[j] >= floor_ms(float(least))).only_enforce_if(lit)
                else:
                    md.add(self.start[j] >= self.start[i] + dur[i] + floor_ms(float(rel.beam_gap_s[g, i, j]))
                           ).only_enforce_if(lit)
            for j in rel.groups[g].tolist():
                present[g, j] = p = md.new_bool_var(f"p_{g}_{j}")
                md.add(p == sum(lit for (_, b), lit in arcs.items() if b == j))
                md.add(self.start[j] >= floor_ms(float(rel.release_s[g] + rel.any_s[g, j]))).only_enforce_if(p)
        self._interference(present, dur)
        if arms:
            self._arms(present, dur)

    def _arms(self, present: dict[tuple[int, int], Any], dur: list[int]) -> None:
        """Per (arm, fruit) literals, one no-overlap per arm over ``[S, place end)`` (item 11), and each arc's
        arm-pair gap (item 19 per pair, as item 20(c))."""
        rel, md = self.rel, self.model
        lit: dict[tuple[int, int], Any] = {}
        busy: dict[int, list[Any]] = {}
        for (g, f), p in present.items():
            arms = [a for a in range(int(rel.grp_off[g]), int(rel.grp_off[g + 1])) if rel.reach[f, a]]
            for a in arms:
                lit[a, f] = md.new_bool_var(f"arm_{a}_{f}")
                size = dur[f] + floor_ms(float(rel.ext_s[f] + rel.t_place_s))
                busy.setdefault(a, []).append(md.new_optional_fixed_size_interval_var(self.start[f], size, lit[a, f],
                                                                                      f"arm_iv_{a}_{f}"))
            md.add(p == sum(lit[a, f] for a in arms))
        for intervals in busy.values():
            md.add_no_overlap(intervals)
        for g, arcs in enumerate(self.arcs):
            up, down = g < len(rel.groups) - 1, g > 0
            for (i, j), arc in arcs.items():
                if i < 0 or j < 0:
                    continue
                least = floor_ms(float(rel.beam_gap_s[g, i, j]))
                for a, b in ((a, b) for a in range(int(rel.grp_off[g]), int(rel.grp_off[g + 1]))
                             for b in range(int(rel.grp_off[g]), int(rel.grp_off[g + 1]))):
                    if (a, i) in lit and (b, j) in lit:
                        c = floor_ms(pair_gap_s(rel.pos[i, 0], rel.pos[i, 2], rel.pos[j, 0], rel.pos[j, 2],
                                                float(rel.ext_s[i]), rel.t_place_s, abs(b - a), b > a, up, down,
                                                rel.d_x_m, *rel.axes))
                        if c > least:
                            md.add(self.start[j] >= self.start[i] + dur[i] + c).only_enforce_if([arc, lit[a, i],
                                                                                                 lit[b, j]])

    def _interference(self, present: dict[tuple[int, int], Any], dur: list[int]) -> None:
        """Items 6-7 on the extend + grasp intervals: one no-overlap per height window, one per inverted pair."""
        rel, md = self.rel, self.model
        fixed = [md.new_fixed_size_interval_var(s, dur[i], f"iv_{i}") for i, s in enumerate(self.start)]
        for win in height_windows(rel):
            if len(win) > 1:
                md.add_no_overlap([fixed[i] for i in win.tolist()])
        z = rel.pos[:, 2]
        for g in range(len(rel.groups) - 1):
            for f in rel.groups[g].tolist():
                for h in rel.groups[g + 1].tolist():
                    if f != h and z[h] - z[f] >= rel.d_z_m - Z_EPS_M:
                        md.add_no_overlap([
                            md.new_optional_fixed_size_interval_var(self.start[f], dur[f], present[g, f], f"u_{f}_{h}"),
                            md.new_optional_fixed_size_interval_var(self.start[h], dur[h], present[g + 1, h],
                                                                    f"d_{f}_{h}")])


class ArmRoutes(RoutesModel):
    """The routes model plus one circuit per arm: a pick's gap also covers its arm's unshortened x travel from its
    previous pick (items 5, 12-13), the ``--arm-routes`` trial (module docstring)."""

    def __init__(self, rel: Relaxation, lower_s: float) -> None:
        super().__init__(rel, lower_s)
        md = self.model
        for g, arcs in enumerate(self.arcs):
            lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
            here = {j: sum(lit for (_, b), lit in arcs.items() if b == j) for j in rel.groups[g].tolist()}
            gap = {j: md.new_int_var(0, self._horizon(), f"gap_{g}_{j}") for j in here}
            for (i, j), lit in arcs.items():
                if j >= 0:
                    least = rel.first_s[g, j] if i < 0 else rel.beam_gap_s[g, i, j]
                    md.add(gap[j] >= floor_ms(float(least))).only_enforce_if(lit)
            arm_lits = {a: {j: md.new_bool_var(f"q_{a}_{j}") for j in here if rel.reach[j, a]} for a in range(lo, hi)}
            for j, h in here.items():
                md.add(sum(arm_lits[a][j] for a in arm_lits if j in arm_lits[a]) == h)
            for a, mine in arm_lits.items():
                self._arm_circuit(a, lo, hi, mine, gap)
            md.add(self.makespan >= floor_ms(float(rel.release_s[g])) + sum(
                floor_ms(float(rel.dur_s[j])) * h + gap[j] for j, h in here.items()) + sum(
                floor_ms(float(rel.tail_s[i])) * lit for (i, b), lit in arcs.items() if b < 0))

    def _arm_circuit(self, a: int, lo: int, hi: int, mine: dict[int, Any], gap: dict[int, Any]) -> None:
        """Arm ``a``'s circuit over the fruits it may pick; an arc ``k -> j`` raises ``gap[j]`` to the unshortened travel."""
        rel, md = self.rel, self.model
        vx, ax = rel.axes[0], rel.axes[1]
        right, left = a > lo, a < hi - 1  # pushed right by a sibling on its left, left by one on its right
        depot = len(rel.fruits)
        circuit: list[tuple[int, int, Any]] = []
        used = md.new_bool_var(f"used_a{a}")
        circuit.append((depot, depot, ~used))
        for j, q in mine.items():
            md.add_implication(q, used)
            circuit.append((j, j, ~q))
            for k, origin in [(-1, float(rel.arm_x0[a]))] + [(k, float(rel.pos[k, 0])) for k in mine if k != j]:
                lit = md.new_bool_var(f"aarc_{a}_{k}_{j}")
                circuit.append((depot if k < 0 else k, j, lit))
                delta = float(rel.pos[j, 0]) - origin
                if _unshortened(right, left, delta):
                    md.add(gap[j] >= floor_ms(axis_time(delta, vx, ax))).only_enforce_if(lit)
            circuit.append((j, depot, md.new_bool_var(f"aend_{a}_{j}")))
        md.add_circuit(circuit)


def arm_routes_bound(rel: Relaxation, lower_s: float, dtime: float) -> tuple[float, str, float]:
    """``(bound s, status, CPU s)`` of :class:`ArmRoutes` on one worker for ``dtime`` deterministic units."""
    from ortools.sat.python import cp_model

    model = ArmRoutes(rel, lower_s)
    solver = cp_model.CpSolver()
    solver.parameters.linearization_level = 2
    solver.parameters.max_deterministic_time = float(dtime)
    solver.parameters.num_workers = 1
    t0 = time.process_time()
    status = solver.solve(model.model)
    return max(lower_s, solver.best_objective_bound * UNIT_S), solver.status_name(status), time.process_time() - t0


def timed_routes_bound(rel: Relaxation, lower_s: float, dtime: float, arms: bool) -> tuple[float, str, float]:
    """``(bound s, status, CPU s)`` of :class:`TimedRoutes` on one worker for ``dtime`` deterministic units."""
    from ortools.sat.python import cp_model

    tm = TimedRoutes(rel, lower_s, arms)
    solver = cp_model.CpSolver()
    solver.parameters.linearization_level = 2
    solver.parameters.max_deterministic_time = float(dtime)
    solver.parameters.num_workers = 1
    solver.parameters.random_seed = 0
    t0 = time.process_time()
    status = solver.solve(tm.model)
    return max(lower_s, solver.best_objective_bound * UNIT_S), solver.status_name(status), time.process_time() - t0


def bound_terms(rel: Relaxation) -> dict[str, float]:
    """The analytic terms of the root bound (``relaxation_bound`` takes their maximum)."""
    windows = height_windows(rel)
    return {"9": analytic_bound(rel), "10": jackson_window_bound(rel), "17/20": setup_load_bound(rel),
            "21": window_setup_bound(rel, windows, window_heads(rel)), "22": exclusive_chain_bound(rel)}


def route_value(rel: Relaxation, g: int, order: list[int]) -> float:
    """Item 25's cost of group ``g``'s route through ``order`` (relaxation indices), its release included."""
    if not order:
        return float(rel.release_s[g])
    total = float(rel.release_s[g] + rel.first_s[g, order[0]] + rel.dur_s[order[0]] + rel.tail_s[order[-1]])
    for i, j in zip(order, order[1:]):
        total += float(rel.beam_gap_s[g, i, j] + rel.dur_s[j])
    return total


def group_slack(rel: Relaxation, robot: Any, result: Any, g: int) -> dict[str, Any]:
    """One group's picks in a run: own-route value, last placement, and the slack per kind (module docstring)."""
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    picks = sorted((a for a in result.trace.attempts if int(robot.arm_group[a.arm_id]) == g), key=lambda a: a.start_s)
    order = [index[a.fruit_id] for a in picks]
    out: dict[str, Any] = {"picks": len(picks), "route": route_value(rel, g, order), "waits": defaultdict(float),
                           "route2": second_order_route_s(rel, g, order)}
    out["end"] = float(result.makespan_s - (picks[-1].place_end_s if picks else 0.0))
    prev_grasp, approach, charged = float(rel.release_s[g]), 0.0, 0.0
    for k, a in enumerate(picks):
        j = order[k]
        ext_start = a.grasp_end_s - robot.t_grasp_s - float(rel.ext_s[j])
        charge = float(rel.first_s[g, j]) if k == 0 else float(rel.beam_gap_s[g, order[k - 1], j])
        wait_from = a.start_s - a.wait_s  # the chosen arm free (its own placement ended), then the kernel's cause
        for kind, dt in (("decided later", a.decided_s - prev_grasp), ("own arm placing", wait_from - a.decided_s),
                         (a.wait_cause or "no cause", a.wait_s)):
            if dt > 1e-9:
                out["waits"][kind] += dt
        approach += ext_start - a.start_s
        charged += charge
        prev_grasp = a.grasp_end_s
    out["approach"], out["charged"] = approach, charged
    out["slack"] = sum(out["waits"].values()) + approach - charged
    return out


def slack_line(name: str, s: dict[str, Any]) -> str:
    """One markdown row of a group's slack."""
    waits = ", ".join(f"{c} {v:.2f}" for c, v in sorted(s["waits"].items())) or "-"
    return (f"| {name} | {s['picks']} | {s['route']:.2f} | {s['route2']:.2f} | {s['charged']:.2f} | {waits} | {s['approach']:.2f} "
            f"| {s['slack']:.2f} | {s['end']:.2f} |")


def descend(rel: Relaxation, orders: list[list[int]], passes: int) -> float:
    """Relocate descent on ``max_g`` :func:`second_order_route_s` from ``orders``: the value it reaches is at least the
    optimum of a second-order routes model (an upper estimate of what such a model could prove)."""
    orders = [list(o) for o in orders]
    vals = [second_order_route_s(rel, g, o) for g, o in enumerate(orders)]
    for _ in range(passes):
        improved = False
        for f in range(len(rel.fruits)):
            src = next(g for g, o in enumerate(orders) if f in o)
            base = orders[src][:]
            orders[src].remove(f)
            v_src = second_order_route_s(rel, src, orders[src])
            best = (max(vals), sum(vals), src, base)
            for g, o in enumerate(orders):
                if f not in set(rel.groups[g].tolist()):
                    continue
                for k in range(len(o) + 1):
                    cand = o[:k] + [f] + o[k:]
                    trial = [vals[h] if h not in (g, src) else (v_src if h == src else 0.0) for h in range(len(orders))]
                    trial[g] = second_order_route_s(rel, g, cand)
                    if (max(trial), sum(trial)) < best[:2]:
                        best = (max(trial), sum(trial), g, cand)
            if best[2] == src and best[3] == base:
                orders[src] = base
                continue
            orders[best[2]] = best[3]
            vals = [second_order_route_s(rel, g, o) for g, o in enumerate(orders)]
            improved = True
        if not improved:
            break
    return max(vals)


def slack_table(rel: Relaxation, robot: Any, result: Any) -> list[str]:
    """The per-group slack rows of one run (markdown)."""
    lines = ["", "| group | picks | own routes' value s | second-order value s | charged gaps s "
             "| waits before the approach s (cause) | approaches s | slack s | end slack s |",
             "|---|---|---|---|---|---|---|---|---|"]
    for g in range(robot.num_groups):
        lines.append(slack_line(robot.groups[g].name, group_slack(rel, robot, result, g)))
    return lines + [""]


def scene_report(spec: str, iters: int, dtime: float, timed: float, search: int, arm_routes: float = 0.0) -> list[str]:
    """The lines printed for one ``family:fruits:seed`` scene."""
    kind, n, seed = spec.split(":")
    robot = paper_robot()
    scene = make_scene(robot, int(n), np.random.default_rng(int(seed)), kind)
    state = PlanningState.from_scene(robot, scene)
    rel = relaxation(state)
    terms = bound_terms(rel)
    routes = solve_relaxation(state, None, 1, 0, model="routes", deterministic_time=dtime)
    lines = [f"**{spec}**: bound terms (s): " + ", ".join(f"item {k} {v:.2f}" for k, v in terms.items())
             + f", routes (25) {routes.lower_bound_s:.2f} ({routes.status})"]
    if arm_routes > 0:
        bound, status, cpu = arm_routes_bound(rel, routes.lower_bound_s, arm_routes)
        lines.append(f"arm routes (trial): bound {bound:.2f} s ({status}, {cpu:.1f} CPU s)")
    for arms in (False, True) if timed > 0 else ():
        bound, status, cpu = timed_routes_bound(rel, routes.lower_bound_s, timed, arms)
        lines.append(f"timed routes{' with arms' if arms else ''} (trial): bound {bound:.2f} s ({status}, {cpu:.1f} CPU s)")
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    opt_routes = [route_value(rel, g, [index[f] for f in o]) for g, o in enumerate(routes.orders)]
    opt2 = [second_order_route_s(rel, g, [index[f] for f in o]) for g, o in enumerate(routes.orders)]
    qf, qa, ql = orders_to_plan(state, routes.orders, arms=routes.arms)
    opt_run = execute_plan(robot, scene, plan_from_arrays(qf, qa, ql))
    lines.append(f"routes optimum: group values {' / '.join(f'{v:.2f}' for v in opt_routes)}, picks "
                 f"{' / '.join(str(len(o)) for o in routes.orders)}, second-order values {' / '.join(f'{v:.2f}' for v in opt2)}; "
                 f"its orders simulate to {opt_run.makespan_s:.2f} s")
    if search > 0:
        lines.append(f"relocate descent on the second-order value from these routes ({search} passes at most): "
                     f"{descend(rel, [[index[f] for f in o] for o in routes.orders], search):.2f} s")
    lines += slack_table(rel, robot, opt_run)
    out = get_planner("best").solve(robot, scene, seed=0, stop=MaxIterations(iters))
    lines.append(f"best-known ({iters} iterations, seed 0): {out.result.makespan_s:.2f} s "
                 f"= {out.result.makespan_s / routes.lower_bound_s:.4f} x bound")
    return lines + slack_table(rel, robot, out.result)


def main() -> None:
    """Print one block per scene (markdown)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="uniform:25:5025,uniform:25:3025,uniform:50:3050")
    ap.add_argument("--iters", type=int, default=6000)
    ap.add_argument("--routes-dtime", type=float, default=20.0)
    ap.add_argument("--timed", type=float, default=0.0, help="deterministic units of the timed-routes trial (0: off)")
    ap.add_argument("--arm-routes", type=float, default=0.0, help="deterministic units of the arm-routes trial (0: off)")
    ap.add_argument("--search", type=int, default=0, help="passes of the second-order relocate descent (0: off)")
    args = ap.parse_args()
    warm_up()
    print(f"machine: {machine_line()}\n")
    for spec in [s for s in args.scenes.split(",") if s]:
        print("\n".join(scene_report(spec, args.iters, args.routes_dtime, args.timed, args.search, args.arm_routes)), flush=True)


if __name__ == "__main__":
    main()
