"""Planners by name, for the CLI and the experiments.

    from harvestplan.planners.registry import get_planner, available_planners
    get_planner("greedy").solve(robot, scene, seed=0)

Register a new planner with :func:`register_planner` (a zero-argument factory, or one that
takes keyword options).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner

_REGISTRY: dict[str, tuple[Callable[..., Planner], str]] = {}


def register_planner(name: str, factory: Callable[..., Planner], description: str) -> None:
    """Add (or replace) a planner factory under ``name``."""
    _REGISTRY[name] = (factory, description)


def available_planners() -> dict[str, str]:
    """Registered planner names and their one-line descriptions."""
    _load_builtins()
    return {k: d for k, (_, d) in _REGISTRY.items()}


def get_planner(name: str, **options: Any) -> Planner:
    """A fresh planner instance by registry name."""
    _load_builtins()
    if name not in _REGISTRY:
        raise HarvestPlanError(f"unknown planner {name!r}; choose one of {sorted(_REGISTRY)}")
    return _REGISTRY[name][0](**options)


_LOADED = False


def _load_builtins() -> None:
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    from harvestplan.planners import cpsat, exact, greedy, lns, replan, rules, sim_ga, tao_ga
    from harvestplan.planners.stop import MaxRuntime

    register_planner("random", rules.RandomPlanner, "uniformly random valid decisions (the paper's random row)")
    register_planner("nearest", rules.NearestPlanner, "nearest available fruit for the arm that can start soonest")
    register_planner("greedy", greedy.GreedyPlanner,
                     "earliest grasp end with one-step lookahead, each candidate timed by the simulator (online)")
    register_planner("greedy-plan", greedy.GreedyOfflinePlanner, "the greedy rule run once; its plan executed as fixed")
    register_planner("tao-ga", tao_ga.TaoGAPlanner,
                     "double-chromosome GA of ref. [32] with MTSP fitness, paper parameters, no replanning")
    register_planner("tao-ga-replan", lambda **kw: replan.ReplanPlanner(tao_ga.TaoGAPlanner(**kw)),
                     "tao-ga, replanning the remaining fruits after failures and new detections")
    register_planner("sim-ga", sim_ga.SimGAPlanner, "the GA of ref. [32] with simulator fitness, seeded with greedy")
    register_planner("sim-ga-replan", lambda **kw: replan.ReplanPlanner(sim_ga.SimGAPlanner(**kw), replan_stop=MaxRuntime(0.5)),
                     "sim-ga, replanning after failures and new detections (0.5 s per replan)")
    register_planner("lns", lns.LNSPlanner, "greedy start + simulator-in-the-loop local search (default stop: 2 s)")
    register_planner("best", lns.BestPlanner,
                     "anytime best-known reference: best of greedy/tao-ga/sim-ga, then LNS (default stop: 4 s)")
    register_planner("best-replan", lambda **kw: replan.ReplanPlanner(lns.BestPlanner(**kw), replan_stop=MaxRuntime(0.5)),
                     "best, replanning after failures and new detections (0.5 s per replan)")
    register_planner("cpsat", cpsat.CPSATPlanner,
                     "CP-SAT on a relaxation (beams as machines): a plan and a proven makespan lower bound (default stop: 5 s)")
    register_planner("exact", exact.ExactPlanner,
                     "branch and bound over the simulator's decisions: the proven optimum, or best plan + bound (default stop: 10 s)")
    _load_learned()


def _load_learned() -> None:
    """The learned planners (``ppo``, ``ppo-best-of-k``); a missing policy file fails only when one runs."""
    try:
        from harvestplan.learning.policy_planner import register
    except ImportError as exc:  # a partial install without the learning stack
        import logging

        logging.getLogger(__name__).info("learned planners unavailable: %s", exc)
        return
    register()
