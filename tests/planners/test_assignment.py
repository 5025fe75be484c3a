"""The hand-written minimum-cost assignment against SciPy's, and its input checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.assignment import min_cost_assignment


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 25), extra=st.integers(0, 5), seed=st.integers(0, 2**31), ties=st.booleans())
def test_optimum_equals_scipy(n: int, extra: int, seed: int, ties: bool) -> None:
    """Same optimal cost as scipy.optimize.linear_sum_assignment, with forbidden pairs and ties."""
    scipy_optimize = pytest.importorskip("scipy.optimize")
    rng = np.random.default_rng(seed)
    a = rng.random((n, n + extra)) * 10.0
    a[rng.random(a.shape) < 0.3] = 1e9
    if ties:
        a = np.round(a)
    rows, cols = min_cost_assignment(a)
    assert rows.tolist() == list(range(n)) and len(set(cols.tolist())) == n
    r2, c2 = scipy_optimize.linear_sum_assignment(a)
    assert a[rows, cols].sum() == pytest.approx(a[r2, c2].sum(), rel=1e-12, abs=1e-9)


def test_small_case_by_hand() -> None:
    """A 3x3 case whose optimum is off the diagonal."""
    a = np.array([[4.0, 1.0, 3.0], [2.0, 0.0, 5.0], [3.0, 2.0, 2.0]])
    _, cols = min_cost_assignment(a)
    assert cols.tolist() == [1, 0, 2] and a[[0, 1, 2], cols].sum() == 5.0


def test_rejects_bad_shapes_and_values() -> None:
    """More rows than columns, or a non-finite cost, is a clear error."""
    with pytest.raises(HarvestPlanError, match="at least as many columns"):
        min_cost_assignment(np.zeros((3, 2)))
    with pytest.raises(HarvestPlanError, match="finite"):
        min_cost_assignment(np.array([[np.inf, 1.0]]))
