"""The window setup bound: simulated runs keep its gaps, and it stays below proven optima and best-known plans."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.planners.cpsat_model import height_windows, jackson_window_bound, relaxation, window_heads
from harvestplan.planners.exact import root_bound
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.planners.window_bound import (
    rest_to_rest_s,
    travel_from_rest_s,
    window_gap_cases,
    window_gaps_s,
    window_setup_bound,
)
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.generators import make_scene
from harvestplan.scene.io import load_scene
from harvestplan.scene.scene import Scene

from planner_helpers import band, proven_optimum, summed_over_runs

FAMILIES = ("uniform", "clumps", "overlap", "clustered", "dense")


def _check_windows(robot, scene, result) -> tuple[int, int]:  # noqa: ANN001
    """Assert consecutive picks of every height window keep the least window gap; (pairs checked, pairs with gap > 0.5 s)."""
    rel = relaxation(PlanningState.from_scene(robot, scene))
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    pos = np.asarray(scene.positions_m)
    ext_start, grasp_end, group = {}, {}, {}
    arm_group = robot.arm_group
    for a in result.trace.attempts:
        e = axis_time(float(pos[a.fruit_id, 1]), robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2)
        ext_start[index[a.fruit_id]] = a.grasp_end_s - robot.t_grasp_s - e
        grasp_end[index[a.fruit_id]] = a.grasp_end_s
        group[index[a.fruit_id]] = int(arm_group[a.arm_id])
    checked, binding = 0, 0
    for win in height_windows(rel):
        gap = window_gaps_s(rel, win)
        _same, cross, _mem = window_gap_cases(rel, win)
        order = sorted((k for k in range(len(win)) if int(win[k]) in ext_start), key=lambda k: ext_start[int(win[k])])
        for i, j in zip(order, order[1:]):
            took = ext_start[int(win[j])] - grasp_end[int(win[i])]
            assert took >= gap[i, j] - 1e-6, (win[i], win[j], gap[i, j])
            g, h = group[int(win[i])], group[int(win[j])]
            if g != h:  # the side-aware cross gap of the groups that made the picks (item 24)
                assert took >= cross[g, h, i, j] - 1e-6, (win[i], win[j], g, h, cross[g, h, i, j])
            checked += 1
            binding += int(gap[i, j] > 0.5)
    return checked, binding


@pytest.mark.parametrize("family", FAMILIES)
def test_simulated_runs_keep_the_window_gaps(robot, family):
    """In random, greedy and LNS runs, consecutive picks of a height window are at least the least window gap apart."""
    checked, binding = summed_over_runs(robot, family, _check_windows, seeds=3, size=lambda s: 8 + 4 * s,
                                        rng_base=9300)
    assert checked > 20 and binding > 3  # the gaps were exercised


def _cross_tightness(robot, scene, result) -> tuple[int, int]:  # noqa: ANN001
    """(consecutive window pairs of two groups, those within 0.02 s of item 27's gap and > 0.05 s above item 24's)."""
    rel = relaxation(PlanningState.from_scene(robot, scene))
    index = {int(f): i for i, f in enumerate(rel.fruits)}
    pos = np.asarray(scene.positions_m)
    ext = {index[a.fruit_id]: a.grasp_end_s - robot.t_grasp_s - axis_time(
        float(pos[a.fruit_id, 1]), robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2) for a in result.trace.attempts}
    end = {index[a.fruit_id]: (a.grasp_end_s, int(robot.arm_group[a.arm_id])) for a in result.trace.attempts}
    _vx, _ax, vz, az = rel.axes
    pairs, tight = 0, 0
    for win in height_windows(rel):
        _same, cross, _mem = window_gap_cases(rel, win)
        order = sorted((k for k in range(len(win)) if int(win[k]) in ext), key=lambda k: ext[int(win[k])])
        for i, j in zip(order, order[1:]):
            (g_end, g), (_, h) = end[int(win[i])], end[int(win[j])]
            if g == h:
                continue
            dist = rel.d_z_m + (1.0 if g < h else -1.0) * (rel.pos[win[j], 2] - rel.pos[win[i], 2])
            pairs += 1
            tight += int(ext[int(win[j])] - g_end <= cross[g, h, i, j] + 0.02
                         and cross[g, h, i, j] > travel_from_rest_s(np.array([dist]), vz, az)[0] + 0.05)
    return pairs, tight


def test_rest_to_rest_cross_gap_is_attained(robot):
    """Item 27's cross gap (a rest-to-rest beam move) is reached within 0.02 s by some runs, above item 24's there."""
    pairs, tight = 0, 0
    for family in ("overlap", "clumps"):
        a, b = summed_over_runs(robot, family, _cross_tightness, seeds=3, size=lambda s: 8 + 4 * s, rng_base=9300)
        pairs, tight = pairs + a, tight + b
    assert pairs > 10 and tight > 0


def test_travel_from_rest_below_rest_to_rest():
    """Travel from rest with a free end is at most the rest-to-rest time (rest_to_rest_s = axis_time), continuous and 0 at 0."""
    d = np.linspace(0.0, 1.0, 401)
    t = travel_from_rest_s(d, 0.3, 1.0)
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0)
    ramp_m = 0.3**2 / 2.0
    assert travel_from_rest_s(np.array([ramp_m + 1e-9]), 0.3, 1.0)[0] == pytest.approx(
        travel_from_rest_s(np.array([ramp_m - 1e-9]), 0.3, 1.0)[0], abs=1e-6)
    assert np.all(t <= np.array([axis_time(x, 0.3, 1.0) for x in d]) + 1e-12)
    assert np.allclose(rest_to_rest_s(d, 0.3, 1.0), [axis_time(x, 0.3, 1.0) for x in d], atol=1e-12)


fruit = st.tuples(st.floats(0.0, 1.2), st.floats(0.05, 0.30), st.floats(0.0, 2.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(band, band, fruit), min_size=2, max_size=6))
def test_window_bound_below_the_exact_optimum(robot, points):
    """On scenes of up to 6 fruits (most in the band both groups reach) the window setup bound is <= the proven optimum."""
    scene = Scene(np.array(points))
    state = PlanningState.from_scene(robot, scene)
    rel = relaxation(state)
    assert window_setup_bound(rel, height_windows(rel), window_heads(rel)) <= proven_optimum(robot, scene) + 1e-6


@pytest.mark.parametrize("family", ("clumps", "overlap"))
def test_window_bound_below_best_known_on_larger_scenes(robot, family):
    """At 25 fruits the window setup bound stays below the best plan LNS finds in a few iterations."""
    scene = make_scene(robot, 25, np.random.default_rng(9200), family)
    state = PlanningState.from_scene(robot, scene)
    lns = get_planner("lns").solve(robot, scene, seed=0, stop=MaxIterations(20)).result.makespan_s
    rel = relaxation(state)
    assert window_setup_bound(rel, height_windows(rel), window_heads(rel)) <= lns + 1e-6


def test_window_bound_raises_the_demo_bound(robot):
    """On the demo scene (most fruits in one window) the root bound is the window setup bound, above Jackson's."""
    state = PlanningState.from_scene(robot, load_scene(Path(str(resources.files("harvestplan.scene") / "data" / "demo25.csv"))))
    rel = relaxation(state)
    win = window_setup_bound(rel, height_windows(rel), window_heads(rel))
    assert win > jackson_window_bound(rel) + 5.0
    assert root_bound(state) == pytest.approx(win)
