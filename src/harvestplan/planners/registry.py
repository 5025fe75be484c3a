"""Planners by name, for the CLI, the experiments and :func:`harvestplan.solver`.

    from harvestplan.planners.registry import get_planner, available_planners
    get_planner("greedy").solve(robot, scene, seed=0)
    get_planner("tao-ga", population=80).solve(robot, scene, seed=0)

Register a new planner with :func:`register_planner` (a factory that takes the planner's keyword
options). Options are checked against the factory's parameters (or those of ``options_of``
for a factory that wraps another planner), and a planner that needs an optional extra
(``cpsat``, ``rl``) raises :class:`~harvestplan.errors.MissingExtraError` naming it.

Planners are plugins found through the entry-point group ``harvestplan.planners`` (see
:func:`_load_builtins`); a third-party package adds its own the same way, in its
``pyproject.toml``::

    [project.entry-points."harvestplan.planners"]
    my_planners = "my_package.planners:register"
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner
from harvestplan.planners.options import check_options, factory_options

log = logging.getLogger(__name__)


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


ENTRY_POINT_GROUP = "harvestplan.planners"
_LOADED = False
_LOAD_LOCK = threading.Lock()  # threads of a server may ask for planners at once: load the plugins once, fully


def _load_builtins() -> None:
    """Run every planner plugin once: each entry point of group ``harvestplan.planners`` is a
    function that takes :func:`register_planner` and calls it for each of its planners (the
    plugin imports nothing of the registry, so no import runs back).

    The package declares three in ``pyproject.toml``: ``harvestplan.planners.catalog:register``
    (the search and rule planners), ``harvestplan.learning.catalog:register`` (the learned
    ones) and ``harvestplan.learning.game_obs:register`` (the paper's method), so this floor
    never imports a higher one. A plugin that fails to import is
    skipped with a log line.
    """
    global _LOADED
    if _LOADED:
        return
    with _LOAD_LOCK:
        if not _LOADED:
            _run_plugins()
            _LOADED = True


def _run_plugins() -> None:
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
