"""The protocol every stopping rule implements (after PyVRP's ``pyvrp/stop/StoppingCriterion``).

A search calls its rule once before each iteration with the best cost it has and the number
of plan evaluations (simulator kernel runs) it made since the previous call, and stops when
the rule returns True::

    while not stop(best_cost, evaluations):
        evaluations = iterate()

What one *iteration* is depends on the planner (its docstring says): a GA generation, a
batch of LNS moves, a chunk of branch-and-bound nodes. A rule keeps state (counts, a start
time), so give every search a fresh one; :func:`fresh` copies a rule that was never called.
"""

from __future__ import annotations

import copy
from typing import Protocol, runtime_checkable


@runtime_checkable
class StoppingCriterion(Protocol):
    """A callable that says when a search should stop."""

    def __call__(self, best_cost: float, evaluations: int = 0) -> bool:
        """True when the search should stop.

        Args:
            best_cost: The best makespan (s) found so far (``inf`` before any).
            evaluations: Plan evaluations made since the previous call.
        """


def fresh(stop: StoppingCriterion) -> StoppingCriterion:
    """An independent copy of ``stop`` (for one more search with the same rule)."""
    return copy.deepcopy(stop)
