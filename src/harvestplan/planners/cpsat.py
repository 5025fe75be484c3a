"""cpsat: an OR-Tools CP-SAT model of a relaxation of the robot: a plan and a proven lower bound.

The relaxation (docs/lower_bound.md gives the proof that it bounds the simulator):

* each group's beam is one machine; each open fruit has one optional interval per group
  that can reach it, and exactly one of them is present;
* the interval is the fruit's **extend + grasp** (the part of the AEG stage that does not
  depend on where the arm comes from); the approach before it is a sequence-dependent setup:
  between consecutive fruits of a group, the beam's vertical travel time
  ``axis_time(|z_i - z_j|)``; before a group's first fruit, the larger of the beam's travel
  from its start height and the best arm's horizontal travel from its start position; before
  any fruit, at least the beam's travel from its start height;
* :meth:`ortools.sat.python.cp_model.CpModel.add_circuit` orders each group's fruits (a
  depot node starts and ends the circuit), plus ``add_no_overlap`` as a redundant constraint;
* the makespan is at least each fruit's grasp end + retract + place; minimise it.

All durations are floored to milliseconds (so the integer model is still a relaxation).
The bound reported is ``max(BestObjectiveBound, analytic bounds)``: never the incumbent.
It is valid, from the initial state of a run, for the simulated makespan of **every**
execution that picks every reachable fruit (static scenes; with retries too, since they
only add work). The plan read from the incumbent (each group's fruits in start order, arms
alternated, then improved one arm choice at a time with the simulator) is executed like any
offline plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim.plan import Plan

UNIT_S = 1e-3


def _floor(x_s: float) -> int:
    return max(0, int(math.floor(x_s / UNIT_S - 1e-6)))


@dataclass(frozen=True)
class Relaxation:
    """Data of the relaxed problem (times in seconds).

    Attributes:
        fruits: Open fruit ids ``[m]``.
        groups: Per group, the indices into ``fruits`` it can reach.
        dur_s: Extend + grasp of each fruit ``[m]``.
        tail_s: Retract + place of each fruit ``[m]``.
        first_s: ``[G, m]`` lower bound of the setup before a group's first fruit.
        any_s: ``[G, m]`` lower bound of the time before any fruit's extension (beam travel).
        setup_s: ``[m, m]`` beam travel time between two fruits.
        release_s: ``[G]`` time each beam becomes free.
    """

    fruits: np.ndarray
    groups: tuple[np.ndarray, ...]
    dur_s: np.ndarray
    tail_s: np.ndarray
    first_s: np.ndarray
    any_s: np.ndarray
    setup_s: np.ndarray
    release_s: np.ndarray


def relaxation(state: PlanningState) -> Relaxation:
    """Build the relaxation's data from a planning state (all times via ``axis_time``)."""
    r = state.robot
    vx, ax = r.axis_x.v_max_mps, r.axis_x.a_max_mps2
    vz, az = r.axis_z.v_max_mps, r.axis_z.a_max_mps2
    fruits = state.open_fruits()
    p = state.pos[fruits]
    m, num_groups = len(fruits), r.num_groups
    ext = np.array([axis_time(y, r.axis_y.v_max_mps, r.axis_y.a_max_mps2) for y in p[:, 1]])
    setup = np.array([[axis_time(p[i, 2] - p[j, 2], vz, az) for j in range(m)] for i in range(m)]).reshape(m, m)
    first, any_ = np.zeros((num_groups, m)), np.zeros((num_groups, m))
    groups = []
    for g in range(num_groups):
        arms = range(int(r.group_arm_offsets[g]), int(r.group_arm_offsets[g + 1]))
        idx = [i for i, f in enumerate(fruits) if state.reach[f, arms.start:arms.stop].any()]
        groups.append(np.array(idx, dtype=np.int64))
        z0 = state.grp_f[g, core.GF_Z]
        for i in idx:
            tz = axis_time(p[i, 2] - z0, vz, az)
            tx = min(axis_time(p[i, 0] - state.arm_f[a, core.AF_X], vx, ax) for a in arms if state.reach[fruits[i], a])
            first[g, i], any_[g, i] = max(tz, tx), tz
    release = np.maximum(state.grp_f[:, core.GF_HELD], state.now_s)
    return Relaxation(fruits, tuple(groups), ext + r.t_grasp_s, ext + r.t_place_s, first, any_, setup, release)


def analytic_bound(rel: Relaxation) -> float:
    """Simple bounds: the hardest single fruit, and the AEG work shared over the groups."""
    m = len(rel.fruits)
    if m == 0:
        return 0.0
    num_groups = len(rel.groups)
    single = np.full(m, np.inf)
    only = [np.zeros(m, dtype=bool) for _ in range(num_groups)]
    count = np.zeros(m, dtype=np.int64)
    for g, idx in enumerate(rel.groups):
        single[idx] = np.minimum(single[idx], rel.release_s[g] + rel.any_s[g, idx] + rel.dur_s[idx] + rel.tail_s[idx])
        count[idx] += 1
        only[g][idx] = True
    bound = float(single.max())
    tail_min = float(rel.tail_s.min())
    bound = max(bound, float(rel.dur_s.sum()) / num_groups + float(rel.release_s.min()) + tail_min)
    for g in range(num_groups):
        mine = only[g] & (count == 1)
        if mine.any():
            bound = max(bound, rel.release_s[g] + float(rel.dur_s[mine].sum()) + float(rel.tail_s[mine].min()))
    return bound


def build_model(rel: Relaxation):  # noqa: ANN201 - (CpModel, variables)
    """The CP-SAT model of the relaxation; returns ``(model, makespan, starts, present)``."""
    from ortools.sat.python import cp_model

    m = len(rel.fruits)
    dur = [_floor(d) for d in rel.dur_s]
    tail = [_floor(t) for t in rel.tail_s]
    horizon = int(sum(dur) + m * _floor(float(rel.setup_s.max(initial=0.0))) + _floor(float(rel.first_s.max(initial=0.0)))
                  + max(tail, default=0) + _floor(float(rel.release_s.max())) + 1)
    model = cp_model.CpModel()
    makespan = model.new_int_var(_floor(analytic_bound(rel)), horizon, "makespan")
    starts: dict[tuple[int, int], Any] = {}
    present: dict[tuple[int, int], Any] = {}
    for g, idx in enumerate(rel.groups):
        intervals, arcs = [], []
        rel_g = _floor(float(rel.release_s[g]))
        for i in idx:
            s = model.new_int_var(rel_g + _floor(rel.any_s[g, i]), horizon, f"start_g{g}_f{i}")
            p = model.new_bool_var(f"present_g{g}_f{i}")
            starts[g, i], present[g, i] = s, p
            intervals.append(model.new_optional_fixed_size_interval_var(s, dur[i], p, f"aeg_g{g}_f{i}"))
            model.add(makespan >= s + dur[i] + tail[i]).only_enforce_if(p)
            lit0 = model.new_bool_var(f"first_g{g}_f{i}")
            model.add(s >= rel_g + _floor(rel.first_s[g, i])).only_enforce_if(lit0)
            arcs += [(0, int(i) + 1, lit0), (int(i) + 1, 0, model.new_bool_var(f"last_g{g}_f{i}")),
                     (int(i) + 1, int(i) + 1, ~p)]
            for j in idx:
                if j != i:
                    lit = model.new_bool_var(f"arc_g{g}_f{i}_f{j}")
                    arcs.append((int(i) + 1, int(j) + 1, lit))
        arcs.append((0, 0, model.new_bool_var(f"empty_g{g}")))
        model.add_circuit(arcs)
        model.add_no_overlap(intervals)
        _add_setups(model, rel, g, idx, starts, dur, arcs)
    for i in range(m):
        model.add_exactly_one(present[g, i] for g in range(len(rel.groups)) if (g, i) in present)
    model.minimize(makespan)
    return model, makespan, starts, present


def _add_setups(model, rel: Relaxation, g: int, idx: np.ndarray, starts: dict, dur: list[int],  # noqa: ANN001
                arcs: list) -> None:
    """Arc (i, j) present => start_j >= start_i + dur_i + beam travel(i, j)."""
    for u, v, lit in arcs:
        if u > 0 and v > 0 and u != v:
            i, j = u - 1, v - 1
            model.add(starts[g, j] >= starts[g, i] + dur[i] + _floor(rel.setup_s[i, j])).only_enforce_if(lit)


@dataclass(frozen=True)
class CPSATOutcome:
    """What one solve of the relaxation gave.

    Attributes:
        lower_bound_s: ``max(cp_bound_s, analytic_s)``, a proven bound (see module docstring).
        cp_bound_s: ``BestObjectiveBound`` of the solver, in seconds.
        analytic_s: The analytic bound.
        relaxed_s: The incumbent's relaxed makespan (nan without a solution).
        status: Solver status name.
        orders: Per group, the fruit ids of the incumbent in start order (empty without one).
    """

    lower_bound_s: float
    cp_bound_s: float
    analytic_s: float
    relaxed_s: float
    status: str
    orders: tuple[tuple[int, ...], ...]


def solve_relaxation(state: PlanningState, time_limit_s: float = 5.0, num_workers: int = 1,
                     seed: int = 0) -> CPSATOutcome:
    """Build, solve and read the relaxation of ``state``."""
    from ortools.sat.python import cp_model

    rel = relaxation(state)
    analytic = analytic_bound(rel)
    if len(rel.fruits) == 0:
        return CPSATOutcome(analytic, 0.0, analytic, 0.0, "EMPTY", tuple(() for _ in rel.groups))
    model, makespan, starts, present = build_model(rel)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit_s)
    solver.parameters.num_workers = int(num_workers)
    solver.parameters.random_seed = int(seed)
    status = solver.solve(model)
    name = solver.status_name(status)
    cp_bound = solver.best_objective_bound * UNIT_S if status in (cp_model.OPTIMAL, cp_model.FEASIBLE, cp_model.UNKNOWN) else 0.0
    orders: list[tuple[int, ...]] = []
    relaxed = float("nan")
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        relaxed = solver.value(makespan) * UNIT_S
        for g, idx in enumerate(rel.groups):
            mine = [i for i in idx if solver.boolean_value(present[g, i])]
            mine.sort(key=lambda i: solver.value(starts[g, i]))
            orders.append(tuple(int(rel.fruits[i]) for i in mine))
    else:
        orders = [() for _ in rel.groups]
    return CPSATOutcome(max(cp_bound, analytic), cp_bound, analytic, relaxed, name, tuple(orders))


def lower_bound(robot: Robot, scene: Scene, time_limit_s: float = 5.0, num_workers: int = 1) -> CPSATOutcome:
    """A proven lower bound on the simulated makespan of any complete run on ``scene`` (positions as given)."""
    return solve_relaxation(PlanningState.from_scene(robot, scene), time_limit_s, num_workers)


def orders_to_plan(state: PlanningState, orders: tuple[tuple[int, ...], ...],
                   max_passes: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kernel-form plan from per-group fruit orders: arms alternated, then improved one pick at a time."""
    r = state.robot
    num_groups = r.num_groups
    length = max([len(o) for o in orders] + [1])
    qf = np.full((num_groups, length), -1, dtype=np.int64)
    qa = np.full((num_groups, length), -1, dtype=np.int64)
    ql = np.array([len(o) for o in orders], dtype=np.int64)
    for g, order in enumerate(orders):
        arms = list(range(int(r.group_arm_offsets[g]), int(r.group_arm_offsets[g + 1])))
        for k, f in enumerate(order):
            ok = [a for a in arms if state.reach[f, a]]
            qf[g, k], qa[g, k] = f, ok[k % len(ok)] if len(ok) > 1 else ok[0]
    best = state.makespan(qf, qa, ql)
    for _ in range(max_passes):
        improved = False
        for g, order in enumerate(orders):
            for k, f in enumerate(order):
                keep = qa[g, k]
                for a in range(int(r.group_arm_offsets[g]), int(r.group_arm_offsets[g + 1])):
                    if a != keep and state.reach[f, a]:
                        qa[g, k] = a
                        ms = state.makespan(qf, qa, ql)
                        if ms < best - 1e-9:
                            best, keep, improved = ms, a, True
                qa[g, k] = keep
        if not improved:
            break
    return qf, qa, ql


class CPSATPlanner(StatePlanner):
    """CP-SAT on the relaxation: a plan to execute and (from a run's start) a proven lower bound.

    Args:
        time_limit_s: Solver time when the caller gives no budget.
        num_workers: CP-SAT search workers.
    """

    name = "cpsat"

    def __init__(self, time_limit_s: float = 5.0, num_workers: int = 1) -> None:
        self.time_limit_s = float(time_limit_s)
        self.num_workers = int(num_workers)

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   time_budget_s: float | None) -> tuple[Plan, dict[str, Any]]:
        t0 = time.perf_counter()
        limit = self.time_limit_s if time_budget_s is None else float(time_budget_s)
        out = solve_relaxation(state, limit, self.num_workers, int(rng.integers(2**31 - 1)))
        if not any(out.orders) and len(state.open_fruits()):
            from harvestplan.planners.greedy import greedy_plan

            qf, qa, ql = greedy_plan(state)[:3]
        else:
            qf, qa, ql = orders_to_plan(state, out.orders)
        info: dict[str, Any] = {"status": out.status, "cp_bound_s": out.cp_bound_s, "analytic_bound_s": out.analytic_s,
                                "relaxed_makespan_s": out.relaxed_s, "solve_time_s": time.perf_counter() - t0}
        if state.misc[core.MI_STEPS] == 0 and state.now_s == 0.0:
            info["lower_bound_s"] = out.lower_bound_s
        return plan_from_arrays(qf, qa, ql), info
