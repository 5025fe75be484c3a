"""Continuous motion with a speed that varies along the row: the run, and the planner's choice of the profile."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.rows import RowJob, SweepGrid
from harvestplan.planners.registry import get_planner
from harvestplan.rows.continuous import moving_scene, run_continuous
from harvestplan.rows.profiles import choose_profile, dwell_profile, pace_profile, work_profile
from harvestplan.rows.tuning import choose_rule
from harvestplan.rows.windows import run_stop_and_go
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


def test_choose_profile_meets_stop_and_gos_share_on_the_model(paper, row):
    """The chosen profile is the fastest candidate reaching max(target, stop-and-go's share on the model)."""
    planner = get_planner("greedy")
    pt = choose_profile(paper, row.public(), planner, target_share=0.8)
    sg = run_stop_and_go(paper, row.public(), planner, choose_rule(paper, row.public(), planner, target_share=0.8).rule)
    assert pt.floor_share == sg.share_of_reachable
    need = max(0.8, pt.floor_share)
    ok = [c for c in pt.candidates if c.share_of_reachable >= need]
    assert ok and pt.result.fruit_per_s == max(c.fruit_per_s for c in ok)
    assert pt.result.share_of_reachable >= need and {c.family for c in pt.candidates} == {"pace", "dwell", "release", "clocked"}
    assert (pt.replay is not None) == (pt.family in ("release", "clocked")) and pt.replay_clock == (pt.family == "clocked")
    for fam in {(c.family, c.crawl_fraction) for c in pt.candidates}:
        scales = [c.scale for c in pt.candidates if (c.family, c.crawl_fraction) == fam]
        assert scales == sorted(scales)
    assert pt.profile.max_speed_mps < paper.axis_x.v_max_mps


def test_dwell_profile_creeps_at_each_stop_for_its_dwell(paper, row):
    """A dwell profile at scale 1 is at each stop's position for that stop's dwell, and drives at the cap between."""
    sg = run_stop_and_go(paper, row.public(), get_planner("greedy"))
    prof = dwell_profile(sg.stops, 1.0, 1e-3, -0.6, 6.0, 0.2)
    start = np.asarray(prof.start_s)
    for s in sg.stops:
        t0 = float(prof.time_at_s(s.platform_x_m + 0.6))
        t1 = float(prof.time_at_s(s.platform_x_m + 0.6 + 1e-3))
        assert t1 - t0 == pytest.approx(s.dwell_s, rel=1e-9) and np.any(np.isclose(start, t0))
    assert max(prof.speeds_mps) == 0.2 and min(prof.speeds_mps) < 1e-3 / sg.stops[0].dwell_s * 1.001
    faster = dwell_profile(sg.stops, 2.0, 1e-3, -0.6, 6.0, 0.2)
    assert float(faster.time_at_s(6.0)) < float(prof.time_at_s(6.0))


def test_row_result_carries_the_real_platform_path(paper, row):
    """A profile run records the platform's position at every speed change; the row plot draws that path."""
    from harvestplan.rows.plot import plot_row

    prof = SpeedProfile.from_pace(np.array([0.0, 1.0, 10.0]), np.array([0.02, 0.005]))
    res = run_continuous(paper, row, get_planner("greedy"), prof, lead_m=0.6)
    path = res.platform_path
    assert path[0].tolist() == [0.0, -0.6] and path[-1, 0] == res.total_time_s
    assert np.allclose(path[:, 1], -0.6 + prof.travel_m(path[:, 0]))
    assert path[1, 0] == pytest.approx(50.0) and path[1, 1] == pytest.approx(0.4)
    fig = plot_row(res, row)
    line = fig.axes[1].lines[0]
    assert np.allclose(line.get_xdata(), path[:, 1]) and np.allclose(line.get_ydata(), path[:, 0])


def test_speed_plan_keys_and_checks():
    """A constant-speed job keeps its old cache key; a profile job has its own; unknown plans are refused."""
    old = RowJob("2x2", 30.0, mode="continuous")
    assert "speed_plan" not in old.key
    assert RowJob("2x2", 30.0, mode="continuous", speed_plan="profile").key != old.key
    jobs = SweepGrid(designs=("2x2",), fruits_per_m=(30.0,), modes=("stop-and-go", "continuous"), speed_plan="profile").jobs()
    assert [j.speed_plan for j in jobs] == ["constant", "profile"]
    with pytest.raises(HarvestPlanError, match="speed plan"):
        SweepGrid(speed_plan="wavy")
