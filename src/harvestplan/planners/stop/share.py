"""A share of another rule's budget, for a search that splits its stop over phases."""

from __future__ import annotations

import math

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop.criterion import StoppingCriterion
from harvestplan.planners.stop.max_evaluations import MaxEvaluations
from harvestplan.planners.stop.max_iterations import MaxIterations
from harvestplan.planners.stop.max_runtime import MaxRuntime
from harvestplan.planners.stop.spec import evaluations_left, iterations_left, time_left_s


class Share:
    """Stop when ``parent`` does, or once ``fraction`` of what ``parent`` had left is used.

    Every call is passed on to ``parent``, so the parent keeps count of the phase's iterations
    and evaluations (the phases of one search spend one budget). The share is taken of each
    counted term (iterations, evaluations, runtime) that ``parent`` has when the share is made,
    rounded up; a parent with none of them (only ``NoImprovement``) gets no share limit.

    Args:
        parent: The whole search's rule.
        fraction: Share of its remaining budget, in (0, 1].
    """

    def __init__(self, parent: StoppingCriterion, fraction: float) -> None:
        if not (isinstance(fraction, (int, float)) and 0.0 < fraction <= 1.0):
            raise HarvestPlanError(f"a budget share must be in (0, 1], got {fraction!r}")
        self.parent, self.fraction = parent, float(fraction)
        own: list[StoppingCriterion] = []
        if (left := evaluations_left(parent)) is not None:
            own.append(MaxEvaluations(math.ceil(fraction * left)))
        if (left := iterations_left(parent)) is not None:
            own.append(MaxIterations(math.ceil(fraction * left)))
        if (secs := time_left_s(parent)) is not None:
            own.append(MaxRuntime(fraction * secs))
        self.own = tuple(own)

    @property
    def counted(self) -> bool:
        """True when the share limits something (the parent has a counted term)."""
        return bool(self.own)

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        done = self.parent(best_cost, evaluations)
        return any([c(best_cost, evaluations) for c in self.own]) or done  # a list: call every rule

    def __repr__(self) -> str:
        return f"Share({self.parent!r}, {self.fraction:g})"
