"""Stop after a number of iterations without a better best cost (deterministic)."""

from __future__ import annotations

from harvestplan.errors import HarvestPlanError

IMPROVE_EPS_S = 1e-9


class NoImprovement:
    """Stop once ``max_iterations`` iterations in a row have not improved the best cost.

    Args:
        max_iterations: Iterations without improvement allowed (>= 0).
    """

    def __init__(self, max_iterations: int) -> None:
        if isinstance(max_iterations, bool) or int(max_iterations) != max_iterations or max_iterations < 0:
            raise HarvestPlanError(f"no-improvement iterations must be a whole number >= 0, got {max_iterations!r}")
        self.max_iterations = int(max_iterations)
        self._best = float("inf")
        self._since = 0

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        if best_cost < self._best - IMPROVE_EPS_S:
            self._best = float(best_cost)
            self._since = 0
        else:
            self._since += 1
        return self._since > self.max_iterations

    def __repr__(self) -> str:
        return f"NoImprovement({self.max_iterations})"
