"""Continuous motion that replays stop-and-go's window plans (rows/replay.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.registry import get_planner
from harvestplan.rows.continuous import run_continuous
from harvestplan.rows.replay import release_profile, replay_queues
from harvestplan.rows.windows import run_stop_and_go
from harvestplan.scene.row import orchard_row


@pytest.fixture(scope="module")
def row():
    """A seeded 3 m row at 12 fruit/m."""
    return orchard_row(np.random.default_rng(5), length_m=3.0, fruits_per_m=12.0)


@pytest.fixture(scope="module")
def sg(paper, row):
    """Stop-and-go over the row (uncapped, whole windows)."""
    return run_stop_and_go(paper, row, get_planner("greedy"))


def test_stops_record_their_picks_and_last_grasp(paper, row, sg):
    """Every stop records its attempts (row fruit ids, arms) and its last grasp before its last placement."""
    ids = [f for s in sg.stops for f, _ in s.picks]
    assert len(ids) == sg.attempts and len(set(ids)) == sg.picked
    for s in sg.stops:
        assert all(0 <= a < paper.num_arms for _, a in s.picks)
        assert (s.grasp_end_s < 0) == (not s.picks) and s.grasp_end_s <= s.dwell_s
    assert not {"picks", "pick_decided_s", "pick_grasp_end_s"} & set(sg.to_dict()["stops"][0])


def test_release_profile_leaves_each_stop_at_its_last_grasp(sg):
    """At scale 1 the creep into each stop lasts that stop's last grasp time; scale 2 halves it."""
    for scale in (1.0, 2.0):
        prof = release_profile(sg.stops, scale, 1e-6, -0.6, 6.0, 0.2)
        for s in sg.stops:
            t0, t1 = (float(prof.time_at_s(s.platform_x_m + 0.6 + d)) for d in (-1e-6, 0.0))
            assert t1 - t0 == pytest.approx(s.grasp_end_s / scale, rel=1e-6)
    assert max(prof.speeds_mps) == 0.2


def test_replay_follows_the_window_plans_in_order(paper, row, sg):
    """Replayed at a scale that leaves slack, continuous motion picks the fruit stop-and-go picked, by the same arms."""
    prof = release_profile(sg.stops, 0.9, 1e-6, -0.6, 6.0, 0.2)
    res = run_continuous(paper, row, get_planner("greedy"), prof, lead_m=0.6, replay=sg.stops)
    assert res.picked == sg.picked
    assert np.array_equal(np.sort(res.picked_x_m), np.sort(sg.picked_x_m))
    queues = replay_queues(paper, sg.stops, prof, -0.6)
    assert sum(len(q) for q in queues) == sg.attempts
    assert all(int(paper.arm_group[a]) == g for g, q in enumerate(queues) for _, a, *_ in q)


def test_replay_needs_a_profile(paper, row, sg):
    """Replaying window plans at one speed is refused with a clear error."""
    with pytest.raises(HarvestPlanError, match="speed profile"):
        run_continuous(paper, row, get_planner("greedy"), 0.01, lead_m=0.6, replay=sg.stops)
