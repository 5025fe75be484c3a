"""Stop after a number of iterations (deterministic: the same on every machine)."""

from __future__ import annotations

from harvestplan.errors import HarvestPlanError


class MaxIterations:
    """Stop once ``max_iterations`` iterations have run.

    Args:
        max_iterations: Iterations allowed (>= 0).
    """

    def __init__(self, max_iterations: int) -> None:
        if isinstance(max_iterations, bool) or int(max_iterations) != max_iterations or max_iterations < 0:
            raise HarvestPlanError(f"max_iterations must be a whole number >= 0, got {max_iterations!r}")
        self.max_iterations = int(max_iterations)
        self._calls = 0

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        self._calls += 1
        return self._calls > self.max_iterations

    @property
    def calls(self) -> int:
        """Iterations counted so far."""
        return self._calls

    def __repr__(self) -> str:
        return f"MaxIterations({self.max_iterations})"
