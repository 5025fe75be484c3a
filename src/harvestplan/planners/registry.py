"""Planners by name, for the CLI and the experiments.

    from harvestplan.planners.registry import get_planner, available_planners
    get_planner("greedy").solve(robot, scene, seed=0)

Register a new planner with :func:`register_planner` (a zero-argument factory, or one that
takes keyword options). Planners are plugins found through the entry-point group
``harvestplan.planners`` (see :func:`_load_builtins`); a third-party package adds its own
the same way, in its ``pyproject.toml``::

    [project.entry-points."harvestplan.planners"]
    my_planners = "my_package.planners:register"
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import logging

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner

log = logging.getLogger(__name__)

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


ENTRY_POINT_GROUP = "harvestplan.planners"
_LOADED = False


def _load_builtins() -> None:
    """Run every planner plugin once: each entry point of group ``harvestplan.planners`` is a
    function that takes :func:`register_planner` and calls it for each of its planners (the
    plugin imports nothing of the registry, so no import runs back).

    The package declares two in ``pyproject.toml``: ``harvestplan.planners.catalog:register``
    (the search and rule planners) and ``harvestplan.learning.policy_planner:register`` (the
    learned ones), so this floor never imports a higher one. A plugin that fails to import
    (a partial install without the learning stack) is skipped with a log line.
    """
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    from importlib.metadata import entry_points

    eps = sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name)
    if not eps:
        log.warning("no %s entry points found: is harvestplan installed (`pip install -e .`)?", ENTRY_POINT_GROUP)
    for ep in eps:
        try:
            plugin = ep.load()
        except ImportError as exc:
            log.info("planner plugin %s unavailable: %s", ep.name, exc)
            continue
        plugin(register_planner)
