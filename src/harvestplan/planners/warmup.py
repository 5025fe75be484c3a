"""Compile (or load from numba's on-disk cache) the planning kernels before a clock starts.

Numba compiles a function on its first call; with ``cache=True`` later processes load the
machine code from ``__pycache__`` instead, which still takes a moment. :func:`warm_up` makes
those first calls on a tiny scene, so that no planner counts compilation in its calculation
time or spends its budget on it (a fresh install showed greedy "calc 10 s" before). Every
planner's ``solve`` calls it before starting its clock. Without numba (the core install
without ``[fast]``) there is nothing to compile and it does nothing.

Each module with kernels registers its own warm-up when it is imported
(:func:`register_warm_up`: ``planners/base.py`` the simulator's, ``greedy.py`` greedy's and
the planning state's, ``lns.py`` (also ``best``'s), ``tao_ga.py``, ``sim_ga.py``, ``exact_search.py`` theirs),
and :func:`warm_up` runs those not run yet. So this module imports no planner (the planners
import it: no cycle). A planner names the modules whose kernels it runs (``Planner.warm_ups``)
and its ``solve`` warms only those and the simulator's (:data:`ALWAYS`): a process that only
runs greedy never compiles the GA, LNS or exact kernels, though the registry imported them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.io import paper_robot
from harvestplan.scene.scene import Scene

WarmUp = Callable[[Robot, Scene], None]

ALWAYS = "harvestplan.planners.base"  # the simulator's warm-up: every planner runs the simulator

_log = logging.getLogger(__name__)
_PENDING: list[tuple[str, WarmUp]] = []  # (registering module, warm-up)
_LOCK = threading.RLock()  # re-entrant: a warm-up may run a planner, whose solve calls warm_up()
_ACTIVE = False  # warm-ups are running (in the thread holding _LOCK)

# three fruits: one per exclusive band of the paper robot and one in the shared band
_POSITIONS_M = ((0.3, 0.1, 0.4), (0.8, 0.15, 1.0), (0.5, 0.2, 1.6))


def warm_up_problem() -> tuple[Robot, Scene]:
    """The paper robot and the three-fruit scene every warm-up runs on."""
    return paper_robot(), Scene(np.array(_POSITIONS_M), name="warm-up")


def register_warm_up(fn: WarmUp) -> WarmUp:
    """Add ``fn(robot, scene)`` to the warm-ups the next :func:`warm_up` runs (usable as a decorator)."""
    with _LOCK:
        _PENDING.append((getattr(fn, "__module__", "") or "", fn))
    return fn


def warm_up(*modules: str) -> None:
    """Run registered warm-ups not run yet, on the paper robot and a three-fruit scene.

    Args:
        modules: Run only the warm-ups registered by these modules (and by :data:`ALWAYS`);
            none given: every pending warm-up.
    """
    global _ACTIVE
    wanted = set(modules) | {ALWAYS} if modules else None
    if not any(wanted is None or m in wanted for m, _ in _PENDING):
        return
    from harvestplan.util.jit import compiled

    if not compiled():  # interpreted kernels (no numba): nothing to compile
        with _LOCK:
            _PENDING.clear()
        return
    with _LOCK:
        if _ACTIVE:  # called again from inside a warm-up (it ran a planner): the outer loop runs the rest
            return
        _ACTIVE = True
        try:
            t0, count = time.perf_counter(), 0
            robot, scene = warm_up_problem()
            while True:
                i = next((i for i, (m, _) in enumerate(_PENDING) if wanted is None or m in wanted), -1)
                if i < 0:
                    break
                _PENDING.pop(i)[1](robot, scene)
                count += 1
            _log.info("%d planning kernel warm-ups in %.2f s (compilation or cache load, not counted)",
                      count, time.perf_counter() - t0)
        finally:
            _ACTIVE = False
