"""Stop after a wall-clock time (results then depend on the machine and its load)."""

from __future__ import annotations

import math
import time

from harvestplan.errors import HarvestPlanError
from harvestplan.util.validate import MAX_BUDGET_S


class MaxRuntime:
    """Stop once ``max_runtime_s`` seconds have passed since the first call.

    Args:
        max_runtime_s: Seconds allowed (0 to one day, ``MAX_BUDGET_S``).
    """

    def __init__(self, max_runtime_s: float) -> None:
        if (isinstance(max_runtime_s, bool) or not isinstance(max_runtime_s, (int, float))
                or not math.isfinite(max_runtime_s) or not 0 <= max_runtime_s <= MAX_BUDGET_S):
            raise HarvestPlanError(f"max_runtime_s must be a number of seconds in [0, {MAX_BUDGET_S:g}], got "
                                   f"{max_runtime_s!r}; a longer search is a typo (inf, 1e9): give seconds")
        self.max_runtime_s = float(max_runtime_s)
        self._start: float | None = None

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        if self._start is None:
            self._start = time.perf_counter()
        return time.perf_counter() - self._start >= self.max_runtime_s

    def time_left_s(self) -> float:
        """Seconds left (the whole limit before the first call)."""
        if self._start is None:
            return self.max_runtime_s
        return max(0.0, self.max_runtime_s - (time.perf_counter() - self._start))

    def __repr__(self) -> str:
        return f"MaxRuntime({self.max_runtime_s:g})"
