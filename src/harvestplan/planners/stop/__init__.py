"""Stopping rules for search planners, one rule per module (after PyVRP's ``pyvrp/stop``).

Every search planner takes ``stop``, a :class:`StoppingCriterion`::

    from harvestplan.planners.stop import MaxIterations, MaxRuntime, MultipleCriteria
    get_planner("lns").solve(robot, scene, seed=0, stop=MaxIterations(500))
    get_planner("best").solve(robot, scene, seed=0, stop=MultipleCriteria([MaxIterations(500), MaxRuntime(10)]))

Iteration, evaluation and no-improvement rules make a run reproducible: the same seed gives
the same plan on every machine and in every process. A runtime rule does not.
"""

from __future__ import annotations

from harvestplan.planners.stop.criterion import StoppingCriterion, fresh
from harvestplan.planners.stop.max_evaluations import MaxEvaluations
from harvestplan.planners.stop.max_iterations import MaxIterations
from harvestplan.planners.stop.max_runtime import MaxRuntime
from harvestplan.planners.stop.multiple_criteria import MultipleCriteria
from harvestplan.planners.stop.no_improvement import NoImprovement
from harvestplan.planners.stop.share import Share
from harvestplan.planners.stop.spec import (
    StopSpecError,
    evaluations_left,
    is_deterministic,
    iterations_left,
    parse_stop,
    time_left_s,
)

__all__ = ["MaxEvaluations", "MaxIterations", "MaxRuntime", "MultipleCriteria", "NoImprovement", "Share",
           "StopSpecError", "StoppingCriterion", "evaluations_left", "fresh", "is_deterministic", "iterations_left", "parse_stop", "time_left_s"]
