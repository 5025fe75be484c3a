"""cpsat: an OR-Tools CP-SAT model of a relaxation of the robot: a plan and a proven lower bound.

The relaxation (docs/lower_bound.md gives the proof that it bounds the simulator; the models
live in :mod:`harvestplan.planners.cpsat_model` and :mod:`harvestplan.planners.cpsat_arms`):

* ``model="arms"`` (default): per fruit an approach start and an extension start; each
  group's beam and each arm is a machine (optional intervals, one arm per fruit); circuits
  give beam z travel and arm x travel between consecutive picks; the approach is at least
  the travel that pushes cannot shorten; fruits whose heights differ by less than ``d_z``
  are picked one at a time (vertical interference between groups).
* ``model="beam"``: the first model (beams only, extend + grasp intervals, z setups), kept
  for comparison.
* ``model="routes"``: each group's picks as one route with the beam gaps between them
  (:mod:`harvestplan.planners.cpsat_routes`): no intervals, much smaller, often solved to
  optimality at 25-50 fruits; a bound for benchmarks (docs/lower_bound.md item 25).

All durations are floored to milliseconds (so the integer model is still a relaxation).
The bound reported is ``max(BestObjectiveBound, analytic bounds)``: never the incumbent;
the analytic bounds are the load and single-fruit bounds and, for the arms model, the
preemptive one-machine bound over each height window. It is valid, from the initial state
of a run, for the simulated makespan of **every** execution that picks every reachable fruit
with one attempt per fruit (static scenes). With retries, ``analytic_s`` (and the whole
``"beam"`` bound) stays proven; the ``"arms"`` CP bound assumes consecutive attempts of an arm
are consecutive picks of the model (docs/lower_bound.md, item 13). The plan read from the
incumbent (each group's fruits in start order with the solver's arms, or arms alternated for
the beam model) is improved one arm choice at a time and then, for a share of the budget,
by the simulator-in-the-loop LNS of :mod:`harvestplan.planners.lns`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.cpsat_model import (
    UNIT_S,
    Relaxation,
    analytic_bound,
    build_model_beam,
    relaxation,
)
from harvestplan.planners.root_bounds import relaxation_bound
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import MaxRuntime, StoppingCriterion, time_left_s
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import Plan

__all__ = ["CPSATOutcome", "CPSATPlanner", "Relaxation", "analytic_bound", "lower_bound", "orders_to_plan",
           "relaxation", "solve_relaxation"]

MODELS = ("arms", "beam", "windows", "routes")  # windows: arms plus the window chains (lower_bound.md item 23);
# routes: the beams' routing relaxation alone (item 25, planners/cpsat_routes.py)


@dataclass(frozen=True)
class CPSATOutcome:
    """What one solve of the relaxation gave.

    Attributes:
        lower_bound_s: ``max(cp_bound_s, analytic_s)``, a proven bound (see module docstring).
        cp_bound_s: ``BestObjectiveBound`` of the solver, in seconds.
        analytic_s: The analytic bounds (load, single fruit; height windows for ``"arms"``);
            proven also for runs with retries.
        relaxed_s: The incumbent's relaxed makespan (nan without a solution).
        status: Solver status name.
        orders: Per group, the fruit ids of the incumbent in start order (empty without one).
        arms: Per group, the arm of each entry of ``orders`` (-1: let the decoder choose).
    """

    lower_bound_s: float
    cp_bound_s: float
    analytic_s: float
    relaxed_s: float
    status: str
    orders: tuple[tuple[int, ...], ...]
    arms: tuple[tuple[int, ...], ...] = ()


def _solve(model, time_limit_s: float | None, num_workers: int, seed: int, linearization: int = 1,  # noqa: ANN001, ANN202
           deterministic_time: float | None = None):
    """Solve with the given limits; ``linearization`` 2 puts the circuits and load cuts in the LP.

    ``deterministic_time`` bounds CP-SAT's work in its own deterministic units: with one
    worker and no wall-clock limit the result is then the same on every machine.
    """
    from ortools.sat.python import cp_model

    solver = cp_model.CpSolver()
    solver.parameters.linearization_level = int(linearization)
    if time_limit_s is not None:
        solver.parameters.max_time_in_seconds = max(0.01, float(time_limit_s))
    if deterministic_time is not None:
        solver.parameters.max_deterministic_time = float(deterministic_time)
    solver.parameters.num_workers = int(num_workers)
    solver.parameters.random_seed = int(seed)
    return solver, solver.solve(model)


def solve_relaxation(state: PlanningState, time_limit_s: float | None = 5.0, num_workers: int = 1,
                     seed: int = 0, model: str = "arms", deterministic_time: float | None = None) -> CPSATOutcome:
    """Build, solve and read the relaxation of ``state`` (``model``: one of :data:`MODELS`).

    ``time_limit_s`` is a wall-clock limit, ``deterministic_time`` one in CP-SAT's deterministic
    units (give at least one).
    """
    if time_limit_s is None and deterministic_time is None:
        raise HarvestPlanError("solve_relaxation needs time_limit_s or deterministic_time")
    from ortools.sat.python import cp_model

    if model not in MODELS:
        raise HarvestPlanError(f"unknown cpsat model {model!r}; choose one of {MODELS}")
    rel = relaxation(state)
    analytic = relaxation_bound(rel) if model != "beam" else analytic_bound(rel)
    if len(rel.fruits) == 0:
        return CPSATOutcome(analytic, 0.0, analytic, 0.0, "EMPTY", tuple(() for _ in rel.groups),
                            tuple(() for _ in rel.groups))
    if model == "beam":
        cp, makespan, starts, present = build_model_beam(rel, analytic)
    elif model == "routes":
        from harvestplan.planners.cpsat_routes import RoutesModel

        rm = RoutesModel(rel, analytic)
        cp, makespan = rm.model, rm.makespan
    else:
        from harvestplan.planners.cpsat_arms import ArmsModel

        am = ArmsModel(rel, analytic, window_chains=model == "windows")
        cp, makespan = am.model, am.makespan
    solver, status = _solve(cp, time_limit_s, num_workers, seed, 1 if model == "beam" else 2, deterministic_time)
    name = solver.status_name(status)
    ok = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    cp_bound = solver.best_objective_bound * UNIT_S if ok or status == cp_model.UNKNOWN else 0.0
    orders: list[tuple[int, ...]] = [() for _ in rel.groups]
    arms: list[tuple[int, ...]] = [() for _ in rel.groups]
    relaxed = float("nan")
    if ok:
        relaxed = solver.value(makespan) * UNIT_S
        for g, idx in enumerate(rel.groups):
            if model == "beam":
                mine = sorted((i for i in idx if solver.boolean_value(present[g, i])),
                              key=lambda i: solver.value(starts[g, i]))
                arms[g] = tuple(-1 for _ in mine)
            elif model == "routes":
                mine, arms[g] = rm.read_group(solver, g)
            else:
                mine, arms[g] = _read_group(solver, am, g, idx)
            orders[g] = tuple(int(rel.fruits[i]) for i in mine)
    return CPSATOutcome(max(cp_bound, analytic), cp_bound, analytic, relaxed, name, tuple(orders), tuple(arms))


def _read_group(solver, am, g: int, idx: np.ndarray) -> tuple[list[int], tuple[int, ...]]:  # noqa: ANN001
    """Group ``g``'s fruit indices in extension-start order and the solver's arm for each."""
    mine = sorted((i for i in idx.tolist() if solver.boolean_value(am.grp_present[g, i])),
                  key=lambda i: solver.value(am.ext_start[i]))
    chosen = {j: a for (a, j), lit in am.arm_present.items() if solver.boolean_value(lit)}
    return mine, tuple(int(chosen[i]) for i in mine)


def lower_bound(robot: Robot, scene: Scene, time_limit_s: float = 5.0, num_workers: int = 1,
                model: str = "arms") -> CPSATOutcome:
    """A proven lower bound on the simulated makespan of any complete run on ``scene`` (positions as given)."""
    return solve_relaxation(PlanningState.from_scene(robot, scene), time_limit_s, num_workers, model=model)


def orders_to_plan(state: PlanningState, orders: tuple[tuple[int, ...], ...], max_passes: int = 2,
                   arms: tuple[tuple[int, ...], ...] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kernel-form plan from per-group fruit orders: the given arms (else alternated), improved one pick at a time."""
    r = state.robot
    num_groups = r.num_groups
    length = max([len(o) for o in orders] + [1])
    qf = np.full((num_groups, length), -1, dtype=np.int64)
    qa = np.full((num_groups, length), -1, dtype=np.int64)
    ql = np.array([len(o) for o in orders], dtype=np.int64)
    for g, order in enumerate(orders):
        group_arms = range(int(r.group_arm_offsets[g]), int(r.group_arm_offsets[g + 1]))
        for k, f in enumerate(order):
            ok = [a for a in group_arms if state.reach[f, a]]
            given = arms[g][k] if g < len(arms) and k < len(arms[g]) else -1
            qf[g, k] = f
            qa[g, k] = given if given in ok else ok[k % len(ok)]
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

    Under a stop with a runtime term, CP-SAT gets ``1 - lns_share`` of that time. Otherwise
    (iteration, evaluation or no-improvement stops) it runs for ``deterministic_time`` of its
    deterministic units on one worker, so the bound and the plan are the same on every
    machine; ``stop`` then bounds the LNS polish (iterations: LNS batches).

    Args:
        time_limit_s: Total planning time when the caller gives no ``stop``.
        num_workers: CP-SAT search workers (one under a deterministic stop).
        model: ``"arms"`` (default), ``"windows"`` (arms plus the height windows' chains, a tighter
            bound and a larger model), ``"routes"`` (the beams' routes alone: small, often solved to
            optimality, item 25 of docs/lower_bound.md) or ``"beam"`` (the first relaxation, for comparison).
        lns_share: Share of the time given to the LNS polish of the decoded plan (0: none).
        deterministic_time: CP-SAT's work limit under a stop without a runtime term.
    """

    name = "cpsat"

    def __init__(self, time_limit_s: float = 5.0, num_workers: int = 1, model: str = "arms",
                 lns_share: float = 0.2, deterministic_time: float = 0.2) -> None:
        if model not in MODELS:
            raise HarvestPlanError(f"unknown cpsat model {model!r}; choose one of {MODELS}")
        if not 0.0 <= lns_share < 1.0:
            raise HarvestPlanError(f"lns_share must be in [0, 1), got {lns_share!r}")
        if not (math.isfinite(deterministic_time) and deterministic_time > 0):
            raise HarvestPlanError(f"deterministic_time must be a finite number > 0, got {deterministic_time!r}")
        self.time_limit_s = MaxRuntime(time_limit_s).max_runtime_s
        self.num_workers = int(num_workers)
        self.model = model
        self.lns_share = float(lns_share)
        self.deterministic_time = float(deterministic_time)

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        from harvestplan.planners.greedy import greedy_plan
        from harvestplan.planners.lns import improve, within

        t0 = time.perf_counter()
        stop = MaxRuntime(self.time_limit_s) if stop is None else stop
        limit = time_left_s(stop)
        seed = int(rng.integers(2**31 - 1))
        if limit is None:
            out = solve_relaxation(state, None, 1, seed, self.model, self.deterministic_time)
        else:
            out = solve_relaxation(state, (1.0 - self.lns_share) * limit, self.num_workers, seed, self.model)
        cands = [greedy_plan(state)[:3]]
        if any(out.orders):
            cands.append(orders_to_plan(state, out.orders, arms=out.arms))
        qf, qa, ql = min(cands, key=lambda q: state.makespan(*q))
        decoded_ms = state.makespan(qf, qa, ql)
        left = None if limit is None else limit - (time.perf_counter() - t0)
        if self.lns_share > 0 and (left is None or left > 0) and int(ql.sum()) > 1:
            qf, qa, ql = improve(state, qf, qa, ql, rng, within(stop, left))[:3]
        info: dict[str, Any] = {"status": out.status, "cp_bound_s": out.cp_bound_s, "analytic_bound_s": out.analytic_s,
                                "relaxed_makespan_s": out.relaxed_s, "decoded_makespan_s": decoded_ms,
                                "solve_time_s": time.perf_counter() - t0}
        if state.steps == 0 and state.now_s == 0.0:
            info["lower_bound_s"] = out.lower_bound_s
        return plan_from_arrays(qf, qa, ql), info
