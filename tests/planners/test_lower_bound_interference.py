"""The v2 relaxation's new constraints: hand-built scenes where they bind, and stay below the optimum."""

from __future__ import annotations

import numpy as np
import pytest
from test_lower_bound import _optimum

from harvestplan.planners.cpsat import lower_bound, relaxation
from harvestplan.planners.cpsat_arms import _unshortened
from harvestplan.planners.cpsat_model import height_windows, jackson_window_bound
from harvestplan.planners.state import PlanningState
from harvestplan.scene.scene import Scene

# two fruits at the same height in the band both groups reach (z in [0.8, 1.2]), far apart in x
SAME_HEIGHT = [[0.1, 0.25, 1.0], [1.1, 0.25, 1.0]]
# a cluster in the band: every pair closer than d_z = 0.3 in height
CLUSTER = [[0.2, 0.2, 0.95], [0.5, 0.3, 1.05], [0.9, 0.25, 1.0], [1.1, 0.15, 1.1]]


def test_same_height_fruits_are_serialised(robot):
    """Two fruits at one height in the overlap band: the bound counts both extend + grasps, and stays <= the optimum."""
    scene = Scene(np.array(SAME_HEIGHT))
    rel = relaxation(PlanningState.from_scene(robot, scene))
    old = lower_bound(robot, scene, time_limit_s=1.0, model="beam")
    new = lower_bound(robot, scene, time_limit_s=1.0)
    opt = _optimum(robot, scene)
    serial = float(rel.dur_s.sum() + rel.tail_s.min())
    assert new.lower_bound_s >= serial - 1e-2  # the interference constraint binds
    assert old.lower_bound_s < serial - 1.0  # ... and the beam-only relaxation misses it
    assert new.lower_bound_s <= opt + 1e-6


def test_cluster_window_bound_below_optimum(robot):
    """A 4-fruit cluster in the band is one height window; its Jackson bound and the CP bound are <= the optimum."""
    scene = Scene(np.array(CLUSTER))
    rel = relaxation(PlanningState.from_scene(robot, scene))
    assert [len(w) for w in height_windows(rel)] == [4]
    opt = _optimum(robot, scene)
    jack = jackson_window_bound(rel)
    new = lower_bound(robot, scene, time_limit_s=2.0)
    assert float(rel.dur_s.sum()) <= jack <= new.lower_bound_s + 1e-6
    assert new.lower_bound_s <= opt + 1e-6


@pytest.mark.parametrize("dz", [0.0, 0.29, 0.31, 0.6])
def test_height_pair_interference_versus_optimum(robot, dz):
    """One fruit per group at heights ``dz`` apart in the band: the bound stays <= the exhaustive optimum."""
    scene = Scene(np.array([[0.2, 0.2, 0.85 + dz], [1.0, 0.2, 0.85]]))
    new = lower_bound(robot, scene, time_limit_s=1.0)
    assert new.lower_bound_s <= _optimum(robot, scene) + 1e-6


def test_push_directions():
    """Only moves against the single push direction keep their full travel time in the approach."""
    assert _unshortened(False, False, 0.3) and _unshortened(False, False, -0.3)
    assert _unshortened(True, False, -0.3) and not _unshortened(True, False, 0.3)
    assert _unshortened(False, True, 0.3) and not _unshortened(False, True, -0.3)
    assert not _unshortened(True, True, 0.0 + 1e-3)


def _fix_run(robot, scene, result, **model_options):  # noqa: ANN001, ANN202, ANN003
    """The v2 model (``ArmsModel`` options: ``model_options``) with every start, extension start and arm fixed to a run's."""
    import math

    from ortools.sat.python import cp_model

    from harvestplan.planners.cpsat_arms import ArmsModel

    rel = relaxation(PlanningState.from_scene(robot, scene))
    am = ArmsModel(rel, 0.0, **model_options)
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    for at in result.trace.attempts:
        i = index[at.fruit_id]
        ext_start = at.grasp_end_s - robot.t_grasp_s - rel.ext_s[i]
        am.model.add(am.app_start[i] == int(math.floor(at.start_s / 1e-3 + 1e-6)))
        am.model.add(am.ext_start[i] == int(math.floor(ext_start / 1e-3 + 1e-6)))
        am.model.add(am.arm_present[at.arm_id, i] == 1)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.max_time_in_seconds = 10.0
    return solver.status_name(solver.solve(am.model))


@pytest.mark.parametrize("seed", range(8))
def test_simulated_runs_satisfy_the_model(robot, seed):
    """Each simulated run, read as (approach start, extension start, arm) per fruit, satisfies every v2 constraint."""
    from harvestplan.planners.registry import get_planner
    from harvestplan.scene.generators import make_scene

    rng = np.random.default_rng(7000 + seed)
    scene = make_scene(robot, int(rng.integers(3, 9)), rng, "clustered" if seed % 2 else "uniform")
    for name, opts in (("random", {}), ("greedy", {}), ("tao-ga", {"population": 10, "iterations": 20})):
        res = get_planner(name, **opts).solve(robot, scene, seed=seed).result
        assert _fix_run(robot, scene, res) in ("OPTIMAL", "FEASIBLE"), (seed, name)
