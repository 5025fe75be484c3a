"""Continuous motion along a row: one simulator for the whole row, speed chosen by the planner."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.registry import get_planner
from harvestplan.rows.continuous import moving_scene, run_continuous
from harvestplan.rows.tuning import choose_speed
from harvestplan.scene.row import orchard_row


@pytest.fixture(scope="module")
def row():
    """A seeded 3 m row at 12 fruit/m."""
    return orchard_row(np.random.default_rng(5), length_m=3.0, fruits_per_m=12.0)


def test_moving_scene_enters_the_window_in_order(paper, row):
    """Fruit ahead of the window appears when it reaches the window's right end, nearer fruit first."""
    scene, p0 = moving_scene(paper, row, 0.01)
    assert p0 == -1.2
    x = scene.positions_m[:, 0]
    assert np.allclose(x, row.scene.positions_m[:, 0] + 1.2)
    assert np.allclose(scene.appear_time_s, (x - 1.2) / 0.01)


def test_lead_puts_part_of_the_window_over_the_row(paper, row):
    """With a lead of half the window, fruit in the row's first 0.6 m is in reach at time 0, the rest enters later."""
    scene, p0 = moving_scene(paper, row, 0.01, lead_m=0.6)
    assert p0 == pytest.approx(-0.6)
    x = row.scene.positions_m[:, 0]
    assert np.all(scene.appear_time_s[x <= 0.6] == 0.0)
    assert np.allclose(scene.appear_time_s[x > 0.6], (x[x > 0.6] - 0.6) / 0.01)
    with pytest.raises(HarvestPlanError, match="lead_m"):
        moving_scene(paper, row, 0.01, lead_m=2.0)


def test_continuous_run_accounts_and_repeats(paper, row):
    """Picked fruit lie on the row, no more than the reachable ones; same seed, same run."""
    a = run_continuous(paper, row, get_planner("greedy"), 0.01)
    b = run_continuous(paper, row, get_planner("greedy"), 0.01)
    assert a.mode == "continuous" and not a.stops
    assert 0 < a.picked <= a.reachable <= a.num_fruits
    assert len(a.picked_x_m) == a.picked and np.all((a.picked_x_m >= 0) & (a.picked_x_m <= 3.0))
    assert a.total_time_s > 0 and 0 < a.arm_utilisation < 1
    da, db = a.to_dict(), b.to_dict()
    da.pop("planning_time_s"), db.pop("planning_time_s")
    assert da == db


def test_faster_platform_picks_less(paper, row):
    """Driving faster leaves more fruit on the tree."""
    slow = run_continuous(paper, row, get_planner("greedy"), 0.005)
    fast = run_continuous(paper, row, get_planner("greedy"), 0.1)
    assert fast.picked < slow.picked


def test_continuous_needs_an_online_planner_and_a_sane_speed(paper, row):
    """Offline planners and speeds the arms cannot track are refused with a clear message."""
    with pytest.raises(HarvestPlanError, match="online"):
        run_continuous(paper, row, get_planner("tao-ga"), 0.01)
    with pytest.raises(HarvestPlanError, match="speed"):
        run_continuous(paper, row, get_planner("greedy"), 0.3)


def test_choose_speed_meets_the_target_on_its_segment(paper, row):
    """The chosen speed is the fastest candidate meeting the target share; candidates bracket the target."""
    sp = choose_speed(paper, row.public(), get_planner("nearest"), target_share=0.8, segment_m=3.0)
    ok = [c for c in sp.candidates if c.share_of_reachable >= 0.8]
    assert ok and sp.speed_mps == max(ok, key=lambda c: c.fruit_per_s).speed_mps
    speeds = [c.speed_mps for c in sp.candidates]
    assert speeds == sorted(speeds) and all(0 < v < paper.axis_x.v_max_mps for v in speeds)
    assert sp.lead_m == pytest.approx(0.6)
    shares = [c.share_of_reachable for c in sp.candidates]
    assert min(shares) < 0.8 <= max(shares)
