"""Stop after a number of plan evaluations (deterministic: the same on every machine)."""

from __future__ import annotations

from harvestplan.errors import HarvestPlanError


class MaxEvaluations:
    """Stop once ``max_evaluations`` plans have been evaluated by the simulator kernel.

    The search checks between iterations, so it may overshoot by one iteration's worth.

    Args:
        max_evaluations: Evaluations allowed (>= 0).
    """

    def __init__(self, max_evaluations: int) -> None:
        if isinstance(max_evaluations, bool) or int(max_evaluations) != max_evaluations or max_evaluations < 0:
            raise HarvestPlanError(f"max_evaluations must be a whole number >= 0, got {max_evaluations!r}")
        self.max_evaluations = int(max_evaluations)
        self.evaluations = 0

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        self.evaluations += int(evaluations)
        return self.evaluations >= self.max_evaluations

    def __repr__(self) -> str:
        return f"MaxEvaluations({self.max_evaluations})"
