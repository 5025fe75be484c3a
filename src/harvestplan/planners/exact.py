"""exact: the proven optimal makespan of the simulator, by branch and bound over its decisions.

The search (:mod:`harvestplan.planners.exact_search`) starts from a good incumbent (the
greedy plan improved by ``warm_start_iterations`` LNS iterations) and explores every plan
the simulator can execute, pruning with a node lower bound. It is exact for the planner's
view of the scene (static scenes: every attempt succeeds), from the start of a run.

One iteration of ``stop`` is a chunk of ``chunk_nodes`` node expansions; its evaluations are
the commits (picks timed by the kernel). When the stop ends the search first, the result
says so (``info["optimal"] = False``) and carries the best plan and the proven bound: the
larger of the root's relaxation bounds (:func:`harvestplan.planners.cpsat_model.analytic_bound`
and the height-window bounds) and the smallest bound of the unexplored part of the tree.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners import exact_search as xs
from harvestplan.planners.beam_arcs import beam_hops
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.state import PlanningState, StatePlanner, plan_from_arrays
from harvestplan.planners.stop import MaxIterations, MaxRuntime, StoppingCriterion, evaluations_left, time_left_s
from harvestplan.planners.warmup import register_warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import Plan
from harvestplan.util.jit import compiled

INTERPRETED_CHECK_NODES = 250  # without numba, a runtime stop is checked this often (about 0.3 s of nodes)
NO_CAP = 1 << 62  # no evaluation limit in a chunk


def root_bound(state: PlanningState) -> float:
    """The relaxation bounds at the root (the analytic ones the ``cpsat`` planner proves too)."""
    from harvestplan.planners.cpsat_model import relaxation
    from harvestplan.planners.root_bounds import relaxation_bound

    return relaxation_bound(relaxation(state))


def path_to_plan(state: PlanningState, best_f: np.ndarray, best_a: np.ndarray, length: int) -> Plan:
    """The plan (per group, picks in decision order) of a decision path; finish decisions are dropped."""
    queues: list[list[tuple[int, int]]] = [[] for _ in range(state.num_groups)]
    for f, a in zip(best_f[:length].tolist(), best_a[:length].tolist(), strict=True):
        if f >= 0:
            queues[int(state.arm_group[a])].append((int(f), int(a)))
    return Plan.from_lists(queues)


class ExactPlanner(StatePlanner):
    """Branch and bound over the simulator's decisions (module docstring).

    Args:
        time_limit_s: Search time when the caller gives no ``stop``.
        chunk_nodes: Node expansions per iteration of ``stop``.
        warm_start_iterations: LNS iterations that improve the greedy incumbent first.
    """

    name = "exact"

    def __init__(self, time_limit_s: float = 10.0, chunk_nodes: int = 20000, warm_start_iterations: int = 50) -> None:
        if chunk_nodes < 1 or warm_start_iterations < 0:
            raise HarvestPlanError("chunk_nodes must be >= 1 and warm_start_iterations >= 0")
        self.time_limit_s = MaxRuntime(time_limit_s).max_runtime_s
        self.chunk_nodes = int(chunk_nodes)
        self.warm_start_iterations = int(warm_start_iterations)

    def incumbent(self, state: PlanningState, rng: np.random.Generator,
                  budget_s: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The starting plan: greedy, improved by a fixed number of LNS iterations (deterministic).

        ``budget_s`` (a runtime stop's time) caps the LNS at half of it.
        """
        from harvestplan.planners.lns import improve, within

        qf, qa, ql, _ = greedy_plan(state)
        if self.warm_start_iterations and int(ql.sum()) > 1:
            warm = within(MaxIterations(self.warm_start_iterations), None if budget_s is None else 0.5 * budget_s)
            qf, qa, ql = improve(state, qf, qa, ql, rng, warm)[:3]
        return qf, qa, ql

    def run_chunk(self, search: xs.SearchArrays, args: tuple, stop: StoppingCriterion) -> None:
        """One iteration of ``stop``: ``chunk_nodes`` node expansions.

        An evaluation term of ``stop`` ends the chunk once it is used up (checked at every node,
        so the overshoot is one node's children, compiled or not). Interpreted (no numba) the
        nodes run in pieces of ``INTERPRETED_CHECK_NODES``, and a runtime term of ``stop`` that
        runs out ends the iteration early; deterministic stops see the same nodes either way,
        so plans stay identical to the compiled ones.
        """
        left = time_left_s(stop)
        piece = self.chunk_nodes if compiled() or left is None else min(self.chunk_nodes, INTERPRETED_CHECK_NODES)
        deadline = None if left is None else time.perf_counter() + left
        cap = evaluations_left(stop)
        evals_left = NO_CAP if cap is None else cap
        done = 0
        while done < self.chunk_nodes and search.scalars[2] == 0 and evals_left > 0:
            n = min(piece, self.chunk_nodes - done)
            before = int(search.scalars[4])
            xs.search_chunk(n, evals_left, *args, *search.kernel())
            done += n
            evals_left -= int(search.scalars[4]) - before
            if deadline is not None and time.perf_counter() >= deadline:
                return

    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        stop = MaxRuntime(self.time_limit_s) if stop is None else stop
        t0 = time.perf_counter()
        qf, qa, ql = self.incumbent(state, rng, time_left_s(stop))
        start_ms = state.makespan(qf, qa, ql)
        root = state.kernel
        search = xs.new_search(root, start_ms)
        w, tail = xs.fruit_times(root.pos, root.rp)
        hop = beam_hops(np.asarray(root.pos), np.asarray(root.reach), state.robot)
        args = (root, w, tail, hop)
        evals = 0
        while search.scalars[2] == 0 and not stop(float(search.best_s[0]), evals):
            before = int(search.scalars[4])
            self.run_chunk(search, args, stop)
            evals = int(search.scalars[4]) - before
        optimal = bool(search.scalars[2])
        best_ms = float(search.best_s[0])
        plan = plan_from_arrays(qf, qa, ql)
        if int(search.scalars[1]) > 0 and best_ms < start_ms:
            plan = path_to_plan(state, search.best_f, search.best_a, int(search.scalars[1]))
        tree = best_ms if optimal else xs.frontier_bound(int(search.scalars[0]), search.opt_lb, search.opt_n,
                                                         search.opt_ptr, best_ms)
        bound = min(best_ms, max(tree, root_bound(state)))
        info: dict[str, Any] = {"optimal": optimal, "status": "OPTIMAL" if optimal else "STOPPED",
                                "nodes": int(search.scalars[3]), "start_makespan_s": start_ms,
                                "predicted_makespan_s": best_ms, "proven_bound_s": bound, "tree_bound_s": tree,
                                "search_time_s": time.perf_counter() - t0}
        if state.steps == 0 and state.now_s == 0.0:
            info["lower_bound_s"] = bound
            if optimal:
                info["optimum_s"] = best_ms
        return plan, info


@register_warm_up
def _warm_up(robot: Robot, scene: Scene) -> None:
    """Compile the branch and bound's kernels (:mod:`harvestplan.planners.warmup`)."""
    xs.warm_up_kernels(PlanningState.from_scene(robot, scene))
