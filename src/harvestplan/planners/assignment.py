"""Minimum-cost assignment (the Hungarian method), for the assignment-based lower bound.

Written by hand on purpose: the library that has it, SciPy (``linear_sum_assignment``), is
about 140 MB, more than half of the core install (issue 14: the core is at most 400 MB), and
a bound that used SciPy only where it happens to be installed would give different proven
bounds, and gaps, on different installs. This one runs everywhere and gives the same numbers.

The method is the shortest-augmenting-path form of the Hungarian algorithm with potentials
(Kuhn 1955, Munkres 1957; the O(n^2 m) formulation of Jonker and Volgenant, 1987), with the
inner loop over columns vectorised in NumPy. ``tests/planners/test_assignment.py`` checks it
against SciPy's optimum where SciPy is installed.
"""

from __future__ import annotations

import numpy as np

from harvestplan.errors import HarvestPlanError


def min_cost_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a minimum-cost assignment of every row to a distinct column.

    Args:
        cost: ``[n, m]`` finite costs with ``n <= m`` (a large finite value stands for a
            forbidden pair).

    Returns:
        ``(rows, cols)``: ``rows = arange(n)`` and ``cols[i]`` the column of row ``i``, as
        ``scipy.optimize.linear_sum_assignment`` returns them; ties are broken by the lowest
        column index, so the result is deterministic.

    Raises:
        HarvestPlanError: More rows than columns, or a cost that is not finite.
    """
    a = np.asarray(cost, dtype=np.float64)
    n, m = a.shape
    if n > m:
        raise HarvestPlanError(f"assignment of {n} rows to {m} columns: needs at least as many columns as rows")
    if not np.isfinite(a).all():
        raise HarvestPlanError("assignment costs must be finite (use a large finite value for a forbidden pair)")
    u = np.zeros(n + 1)  # row potentials (1-based; 0 is the virtual start)
    v = np.zeros(m + 1)  # column potentials
    owner = np.zeros(m + 1, dtype=np.int64)  # owner[j]: the row holding column j (0: free)
    way = np.zeros(m + 1, dtype=np.int64)  # the previous column on the shortest path to j
    for i in range(1, n + 1):
        owner[0] = i
        j0 = 0
        minv = np.full(m + 1, np.inf)
        used = np.zeros(m + 1, dtype=bool)
        while True:
            used[j0] = True
            i0 = owner[j0]
            free = ~used[1:]
            reduced = a[i0 - 1] - u[i0] - v[1:]
            better = free & (reduced < minv[1:])
            minv[1:][better] = reduced[better]
            way[1:][better] = j0
            masked = np.where(free, minv[1:], np.inf)
            j1 = int(np.argmin(masked)) + 1
            delta = masked[j1 - 1]
            u[owner[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if owner[j0] == 0:
                break
        while j0:  # flip the augmenting path
            j1 = int(way[j0])
            owner[j0] = owner[j1]
            j0 = j1
    cols = np.empty(n, dtype=np.int64)
    for j in range(1, m + 1):
        if owner[j]:
            cols[owner[j] - 1] = j - 1
    return np.arange(n, dtype=np.int64), cols
