"""The exclusive-chain bound (docs/lower_bound.md item 22) against proven optima and plans (planners/root_bounds.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.planners.cpsat_model import relaxation, setup_load_bound
from harvestplan.planners.registry import get_planner
from harvestplan.planners.root_bounds import exclusive_chain_bound, relaxation_bound
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene

from planner_helpers import band, lower, proven_optimum, upper


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(upper, upper, upper, lower, band), min_size=2, max_size=6))
def test_exclusive_chain_bound_below_the_exact_optimum(robot, points):  # noqa: ANN001
    """On scenes of up to 6 fruits (most reachable by one group only) the bound is <= the proven optimum."""
    scene = Scene(np.array(points))
    assert exclusive_chain_bound(relaxation(PlanningState.from_scene(robot, scene))) <= proven_optimum(robot, scene) + 1e-6


@pytest.mark.parametrize("family", ("clumps", "uniform"))
def test_exclusive_chain_bound_below_plans_on_larger_scenes(robot, family):  # noqa: ANN001
    """At 40 fruits the bound stays below the plan LNS finds in a few iterations."""
    scene = make_scene(robot, 40, np.random.default_rng(9400), family)
    lns = get_planner("lns").solve(robot, scene, seed=0, stop=MaxIterations(10)).result.makespan_s
    assert 0.0 < exclusive_chain_bound(relaxation(PlanningState.from_scene(robot, scene))) <= lns + 1e-6


def test_exclusive_chain_bound_binds_on_a_one_sided_scene(robot):  # noqa: ANN001
    """Where one group must pick most fruits, the chain bound is above the setup load bounds and is the root bound."""
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(0.0, 1.2, 30), rng.uniform(0.05, 0.3, 30), rng.uniform(1.3, 1.9, 30)])
    pts[:3, 2] = 0.3  # three fruits only the lower group reaches
    rel = relaxation(PlanningState.from_scene(robot, Scene(pts)))
    chain = exclusive_chain_bound(rel)
    assert chain > setup_load_bound(rel) + 1.0
    assert relaxation_bound(rel) == chain
