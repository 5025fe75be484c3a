"""The CP-SAT model's height-window chains (model="windows", docs/lower_bound.md item 23)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_lower_bound_interference import _fix_run
from test_window_bound import band, fruit  # the same band-heavy scenes as the window bound's test

from harvestplan.planners.cpsat import solve_relaxation
from harvestplan.planners.state import PlanningState
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene

from planner_helpers import proven_optimum, simulated_runs


@pytest.mark.parametrize("seed", range(6))
def test_simulated_runs_satisfy_the_window_chains(robot, seed):
    """Random, greedy and LNS runs on band-heavy scenes, fixed into the windows model, keep it feasible."""
    rng = np.random.default_rng(7100 + seed)
    scene = make_scene(robot, int(rng.integers(6, 13)), rng, ("overlap", "clumps", "uniform")[seed % 3])
    for name, res in simulated_runs(robot, scene, seed):
        assert _fix_run(robot, scene, res, window_chains=True) in ("OPTIMAL", "FEASIBLE"), (seed, name)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(band, band, fruit), min_size=2, max_size=6))
def test_windows_bound_between_the_arms_relaxation_and_the_optimum(robot, points):
    """Up to 6 fruits, most in the shared band: arms relaxation <= windows relaxation <= exact's proven optimum."""
    scene = Scene(np.array(points))
    state = PlanningState.from_scene(robot, scene)
    opt = proven_optimum(robot, scene)
    arms = solve_relaxation(state, 10.0, model="arms")
    wins = solve_relaxation(state, 10.0, model="windows")
    assert wins.lower_bound_s <= opt + 1e-6
    if arms.status == "OPTIMAL" and wins.status == "OPTIMAL":
        assert wins.relaxed_s >= arms.relaxed_s - 1e-6
