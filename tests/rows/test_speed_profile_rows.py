"""Continuous motion with a speed that varies along the row: the run, and the planner's choice of the profile."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.rows import RowJob, SweepGrid
from harvestplan.planners.registry import get_planner
from harvestplan.rows.continuous import moving_scene, run_continuous
from harvestplan.rows.profiles import choose_profile, pace_profile, work_profile
from harvestplan.scene.row import orchard_row
from harvestplan.sim.platform_profile import SpeedProfile


@pytest.fixture(scope="module")
def row():
    """A seeded 3 m row at 12 fruit/m."""
    return orchard_row(np.random.default_rng(5), length_m=3.0, fruits_per_m=12.0)


def test_one_speed_profile_runs_as_the_constant_speed(paper, row):
    """A profile whose segments all have one speed picks the same fruit in the same time as that speed."""
    a = run_continuous(paper, row, get_planner("greedy"), 0.01, lead_m=0.6)
    b = run_continuous(paper, row, get_planner("greedy"), SpeedProfile((0.0, 50.0, 90.0), (0.01, 0.01, 0.01)), lead_m=0.6)
    assert b.picked == a.picked and np.array_equal(np.sort(b.picked_x_m), np.sort(a.picked_x_m))
    assert b.total_time_s == pytest.approx(a.total_time_s, rel=1e-9)
    assert b.rule["speed_mps"] == pytest.approx(0.01)


def test_fruit_enters_the_window_on_the_profile(paper, row):
    """Under a profile, a fruit appears when the travelled platform brings it to the window's right end."""
    prof = SpeedProfile.from_pace(np.array([0.0, 1.0, 10.0]), np.array([0.02, 0.005]))
    scene, _ = moving_scene(paper, row, prof)
    x = scene.positions_m[:, 0] - 1.2
    assert np.allclose(scene.appear_time_s, np.where(x <= 1.0, x / 0.02, 50.0 + (x - 1.0) / 0.005))


def test_pace_follows_the_work(paper, row):
    """The profile is slower where a window took longer to clear standing still, and scales with the scale."""
    x, pace = work_profile(paper, row.public(), get_planner("greedy"))
    assert x.size >= 2 and np.all(pace > 0)
    slow = pace_profile(paper, x, pace, 1.0, -0.6, 4.0, 0.2)
    fast = pace_profile(paper, x, pace, 2.0, -0.6, 4.0, 0.2)
    assert np.allclose(np.asarray(fast.speeds_mps), np.minimum(2 * np.asarray(slow.speeds_mps), 0.2))
    i, j = int(np.argmax(pace)), int(np.argmin(pace))
    assert slow.speeds_mps[0] > 0 and (i == j or 1.0 / pace[i] < 1.0 / pace[j])


def test_choose_profile_meets_the_target_on_the_model(paper, row):
    """The chosen scale is the fastest candidate meeting the target; candidates are ordered and bracket it."""
    pt = choose_profile(paper, row.public(), get_planner("nearest"), target_share=0.8)
    ok = [c for c in pt.candidates if c.share_of_reachable >= 0.8]
    assert ok and pt.scale == max(ok, key=lambda c: c.fruit_per_s).scale
    scales = [c.scale for c in pt.candidates]
    assert scales == sorted(scales)
    assert pt.profile.max_speed_mps < paper.axis_x.v_max_mps


def test_speed_plan_keys_and_checks():
    """A constant-speed job keeps its old cache key; a profile job has its own; unknown plans are refused."""
    old = RowJob("2x2", 30.0, mode="continuous")
    assert "speed_plan" not in old.key
    assert RowJob("2x2", 30.0, mode="continuous", speed_plan="profile").key != old.key
    jobs = SweepGrid(designs=("2x2",), fruits_per_m=(30.0,), modes=("stop-and-go", "continuous"), speed_plan="profile").jobs()
    assert [j.speed_plan for j in jobs] == ["constant", "profile"]
    with pytest.raises(HarvestPlanError, match="speed plan"):
        SweepGrid(speed_plan="wavy")
