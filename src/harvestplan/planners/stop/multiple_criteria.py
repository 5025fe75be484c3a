"""Stop when any of several rules says so."""

from __future__ import annotations

from collections.abc import Sequence

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop.criterion import StoppingCriterion


class MultipleCriteria:
    """Stop as soon as one of ``criteria`` does (every rule is called each time, so all keep count).

    Args:
        criteria: One or more stopping rules.
    """

    def __init__(self, criteria: Sequence[StoppingCriterion]) -> None:
        if len(criteria) == 0:
            raise HarvestPlanError("MultipleCriteria needs at least one stopping rule")
        self.criteria = tuple(criteria)

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        return any([c(best_cost, evaluations) for c in self.criteria])  # a list: call every rule

    def __repr__(self) -> str:
        return "MultipleCriteria([" + ", ".join(repr(c) for c in self.criteria) + "])"
