"""How far from optimal a plan is: the proven lower bound, the gap to it, the optimum when proven.

Every plan of a static scene gets a bound: the planner's own (``cpsat``'s CP-SAT bound,
``exact``'s tree bound or optimum) or else the analytic relaxation bounds at the start of
the run (:func:`harvestplan.planners.exact.root_bound`, milliseconds to compute;
docs/lower_bound.md proves them). Dynamic scenes (retries, drops, late fruits, noise) get
none: the bounds assume one attempt per fruit at the planners' positions.
"""

from __future__ import annotations

from typing import Any

from harvestplan.planners.base import PlanResult
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene


def analytic_lower_bound(robot: Robot, scene: Scene) -> float | None:
    """The analytic lower bound of a static scene (None for a dynamic one)."""
    from harvestplan.planners.exact import root_bound
    from harvestplan.planners.state import PlanningState

    if scene.is_dynamic:
        return None
    return root_bound(PlanningState.from_scene(robot, scene.public()))


def plan_quality(result: PlanResult, robot: Robot, scene: Scene, bound_s: float | None = None) -> dict[str, Any]:
    """``lower_bound_s``, ``gap`` (makespan / bound - 1), ``optimum_s`` (when ``exact`` proved it).

    Args:
        result: A planner's result.
        robot, scene: What it planned for.
        bound_s: A bound already known for this scene (for example the best of several planners).
    """
    return quality_of(result.result.makespan_s, result.lower_bound_s, result.info, robot, scene, bound_s)


def quality_of(makespan_s: float, planner_bound_s: float | None, info: dict[str, Any], robot: Robot, scene: Scene,
               bound_s: float | None = None) -> dict[str, Any]:
    """:func:`plan_quality` from the parts of a result (a makespan, the planner's bound and info)."""
    if scene.is_dynamic:
        return {"lower_bound_s": None, "gap": None, "optimum_s": None}
    known = [b for b in (planner_bound_s, bound_s) if b is not None]
    lb = max(known) if known else analytic_lower_bound(robot, scene)
    gap = None if lb is None or lb <= 0 else makespan_s / lb - 1.0
    return {"lower_bound_s": lb, "gap": gap, "optimum_s": info.get("optimum_s")}
