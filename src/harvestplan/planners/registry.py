"""Planners by name, for the CLI, the experiments and :func:`harvestplan.solver`.

    from harvestplan.planners.registry import get_planner, available_planners
    get_planner("greedy").solve(robot, scene, seed=0)
    get_planner("tao-ga", population=80).solve(robot, scene, seed=0)

Register a new planner with :func:`register_planner` (a factory that takes the planner's keyword
options). Options are checked against the factory's parameters (or those of ``options_of``
for a factory that wraps another planner), and a planner that needs an optional extra
(``cpsat``, ``rl``) raises :class:`~harvestplan.errors.MissingExtraError` naming it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner
from harvestplan.planners.options import check_options, factory_options


@dataclass(frozen=True)
class PlannerInfo:
    """What the registry knows about one planner.

    Attributes:
        name: Registry name.
        factory: Builds the planner from keyword options.
        description: One line for ``harvestplan planners``.
        extra: The optional extra it needs (``"cpsat"``, ``"rl"``), or None for the core.
        options_of: The callable whose parameters are the planner's options (default: factory).
    """

    name: str
    factory: Callable[..., Planner]
    description: str
    extra: str | None = None
    options_of: Callable[..., Any] | None = None

    @property
    def available(self) -> bool:
        """Whether the planner's extra (if any) is installed."""
        from harvestplan.util.extras import has_extra

        return self.extra is None or has_extra(self.extra)

    def options(self) -> dict[str, Any]:
        """Option names and their defaults."""
        return factory_options(self.options_of or self.factory)


_REGISTRY: dict[str, PlannerInfo] = {}


def register_planner(name: str, factory: Callable[..., Planner], description: str, *, extra: str | None = None,
                     options_of: Callable[..., Any] | None = None) -> None:
    """Add (or replace) a planner factory under ``name`` (see :class:`PlannerInfo`)."""
    _REGISTRY[name] = PlannerInfo(name, factory, description, extra, options_of)


def available_planners() -> dict[str, str]:
    """Registered planner names and their one-line descriptions."""
    _load_builtins()
    return {k: info.description for k, info in _REGISTRY.items()}


def usable_planners() -> list[str]:
    """Registered planners whose extra is installed (what this installation can run)."""
    _load_builtins()
    return [k for k, info in _REGISTRY.items() if info.available]


def planner_info(name: str) -> PlannerInfo:
    """The registry entry of ``name``; unknown names raise a :class:`HarvestPlanError` listing the known ones."""
    _load_builtins()
    if name not in _REGISTRY:
        raise HarvestPlanError(f"unknown planner {name!r}; choose one of {sorted(_REGISTRY)}")
    return _REGISTRY[name]


def get_planner(name: str, **options: Any) -> Planner:
    """A fresh planner instance by registry name, with its options checked."""
    from harvestplan.util.extras import require_extra

    info = planner_info(name)
    check_options(name, info.options(), options)
    if info.extra is not None:
        require_extra(info.extra, f"the {name} planner")
    return info.factory(**options)


_LOADED = False


def _load_builtins() -> None:
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    from harvestplan.planners import cpsat, greedy, lns, replan, rules, sim_ga, tao_ga

    register_planner("random", rules.RandomPlanner, "uniformly random valid decisions (the paper's random row)")
    register_planner("nearest", rules.NearestPlanner, "nearest available fruit for the arm that can start soonest")
    register_planner("greedy", greedy.GreedyPlanner,
                     "earliest grasp end with one-step lookahead, each candidate timed by the simulator (online)")
    register_planner("greedy-plan", greedy.GreedyOfflinePlanner, "the greedy rule run once; its plan executed as fixed")
    register_planner("tao-ga", tao_ga.TaoGAPlanner,
                     "double-chromosome GA of ref. [32] with MTSP fitness, paper parameters, no replanning")
    register_planner("tao-ga-replan", lambda **kw: replan.ReplanPlanner(tao_ga.TaoGAPlanner(**kw)),
                     "tao-ga, replanning the remaining fruits after failures and new detections",
                     options_of=tao_ga.TaoGAPlanner)
    register_planner("sim-ga", sim_ga.SimGAPlanner, "the GA of ref. [32] with simulator fitness, seeded with greedy")
    register_planner("sim-ga-replan", lambda **kw: replan.ReplanPlanner(sim_ga.SimGAPlanner(**kw), replan_budget_s=0.5),
                     "sim-ga, replanning after failures and new detections (0.5 s per replan)",
                     options_of=sim_ga.SimGAPlanner)
    register_planner("lns", lns.LNSPlanner, "greedy start + simulator-in-the-loop local search (2 s)")
    register_planner("best", lns.BestPlanner, "anytime best-known reference: best of greedy/tao-ga/sim-ga, then LNS (4 s)")
    register_planner("best-replan", lambda **kw: replan.ReplanPlanner(lns.BestPlanner(**kw), replan_budget_s=0.5),
                     "best, replanning after failures and new detections (0.5 s per replan)",
                     options_of=lns.BestPlanner)
    register_planner("cpsat", cpsat.CPSATPlanner,
                     "CP-SAT on a relaxation (beams as machines): a plan and a proven makespan lower bound (5 s)",
                     extra="cpsat")
    _load_learned()


def _load_learned() -> None:
    """The learned planners (``ppo``, ``ppo-best-of-k``); torch loads only when one is made."""
    from harvestplan.learning.policy_planner import register

    register()
