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
    from harvestplan.planners import rules

    register_planner("random", rules.RandomPlanner, "uniformly random valid decisions (the paper's random row)")
    register_planner("nearest", rules.NearestPlanner, "nearest available fruit for the arm that can start soonest")
