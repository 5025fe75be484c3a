"""Continuous motion on stop-and-go's own clock (rows/clocked_replay.py) and Simulator.wait_until."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from harvestplan.planners.registry import get_planner
from harvestplan.rows.clocked_replay import clocked_lead_m, clocked_profile, clocked_rounds, hold_switch_s
from harvestplan.rows.continuous import run_continuous
from harvestplan.rows.replay import CLOCK_CRAWL_M, CRAWL_M, replay_queues
from harvestplan.rows.result import StopRecord
from harvestplan.rows.windows import run_stop_and_go, window_m
from harvestplan.scene.row import orchard_row
from harvestplan.sim.simulator import Simulator


@pytest.fixture(scope="module")
def row():
    """A seeded 4 m row at 15 fruit/m."""
    return orchard_row(np.random.default_rng(11), length_m=4.0, fruits_per_m=15.0)


@pytest.fixture(scope="module")
def sg(paper, row):
    """Stop-and-go over the row (uncapped, whole windows)."""
    return run_stop_and_go(paper, row, get_planner("greedy"))


def _clocked_run(robot, row, sg, extra=None):
    x_lo, x_hi = window_m(robot)
    lead = clocked_lead_m(robot)
    p0 = -x_hi + lead
    switch, defer, extra0 = hold_switch_s(robot, sg.stops, row.scene.positions_m)
    prof = clocked_profile(sg.stops, [h[2] for h in defer], p0, row.length_m + 2 * x_hi - x_lo - lead, 0.2, switch,
                           extra0 if extra is None else extra)
    res = run_continuous(robot, row, get_planner("greedy"), prof, lead_m=lead, replay=sg.stops, replay_clock=True,
                         replay_defer=defer)
    return res, prof, p0


def test_clocked_replay_runs_every_window_as_standing_still(paper, row, sg):
    """On stop-and-go's clock every pick is decided and grasped when stop-and-go's was (from each arrival), the same fruit."""
    res, prof, p0 = _clocked_run(paper, row, sg)
    assert res.picked == sg.picked
    assert Counter(res.picked_x_m.tolist()) == Counter(sg.picked_x_m.tolist())
    switch, defer, _ = hold_switch_s(paper, sg.stops, row.scene.positions_m)
    queues = replay_queues(paper, sg.stops, prof, p0, clock=True, defer=defer)
    planned = {(f, a): nb for q in queues for f, a, _, nb in q}
    grasp = {}
    for s, (_, _, crawl_m) in zip(sg.stops, defer, strict=True):
        arrive_s = float(prof.time_at_s(max(s.platform_x_m - p0 - crawl_m, 0.0)))
        grasp.update({fa: arrive_s + g for fa, g in zip(s.picks, s.pick_grasp_end_s)})
    attempts = _trace(paper, row, prof, queues).trace.attempts
    assert len(attempts) == sg.attempts
    for att in attempts:
        assert att.decided_s == pytest.approx(planned[(att.fruit_id, att.arm_id)], abs=1e-4)  # the creep moves fruit by up to 1 µm
        assert att.grasp_end_s == pytest.approx(grasp[(att.fruit_id, att.arm_id)], abs=1e-4)


def _trace(robot, row, prof, queues):
    from harvestplan.rows.continuous import moving_scene
    from harvestplan.rows.replay import drive_replay

    scene, _ = moving_scene(robot, row, prof, clocked_lead_m(robot))
    sim = Simulator(robot, scene, k_max=4 * scene.num_fruits + 2000, platform_speed_mps=prof)
    drive_replay(sim, queues)
    return sim.result()


def test_clocked_rounds_stop_when_the_share_is_reached(paper, row, sg):
    """The first round already reaches stop-and-go's share here, so it is the only candidate, at scale 1."""
    x_lo, x_hi = window_m(paper)
    lead = clocked_lead_m(paper)
    out = clocked_rounds(paper, sg.stops, row.scene.positions_m, sg.share_of_reachable,
                         lambda pr, d: run_continuous(paper, row, get_planner("greedy"), pr, lead_m=lead, replay=sg.stops,
                                                      replay_clock=True, replay_defer=d),
                         -x_hi + lead, row.length_m + 2 * x_hi - x_lo - lead, 0.2)
    assert len(out) == 1 and out[0][0].scale == 1.0 and out[0][0].family == "clocked"
    assert out[0][0].share_of_reachable == pytest.approx(sg.share_of_reachable)


def test_wait_until_moves_the_group_on_and_ignores_the_past(paper, scene25):
    """wait_until hands the turn to the next group and brings the waiting one back at that time; a past time changes nothing."""
    sim = Simulator(paper, scene25)
    g = sim.deciding_group
    sim.wait_until(-1.0)
    assert sim.deciding_group == g and sim.now_s == 0.0
    sim.wait_until(5.0)
    assert sim.deciding_group != g and sim.now_s == 0.0  # the other group decides first
    sim.wait_until(7.0)
    assert sim.deciding_group == g and sim.now_s == 5.0


def _stop(picks, decided, grasp):
    return StopRecord(0.0, 0.0, 30.0, 0.0, len(picks), len(picks), len(picks), max(grasp), tuple(picks), tuple(decided),
                      tuple(grasp))


def test_hold_switch_keeps_fruit_on_reach_limits_in_reach(paper):
    """A fruit on its arm's x_max makes the hold creep past the stop; with one on another arm's x_min too, the switch
    falls between them, or the x_max pick is deferred after the group's other picks and the hold lengthened."""
    x_max0, x_min1 = paper.arms[0].x_max_m, paper.arms[1].x_min_m
    pos = np.array([[x_max0, 0.1, 1.5], [x_min1, 0.1, 1.5], [0.5, 0.1, 1.5]])
    sw, defer, extra = hold_switch_s(paper, [_stop([(0, 0), (2, 1)], [0.0, 6.0], [5.0, 11.0])], pos)
    assert sw[0] == 0.0 and defer[0][1] == () and extra[0] == 0.0 and defer[0][2] == CRAWL_M
    sw, defer, extra = hold_switch_s(paper, [_stop([(1, 1), (0, 0)], [0.0, 20.0], [5.0, 30.0])], pos)
    assert 0.0 < sw[0] < 30.0 and defer[0][1] == () and extra[0] == 0.0  # x_min fruit done by 5 s, x_max one extends at ~26 s
    assert defer[0][2] == CLOCK_CRAWL_M < 1e-9  # a switching hold creeps within the simulator's reach tolerance
    sw, defer, extra = hold_switch_s(paper, [_stop([(0, 0), (1, 1)], [0.0, 20.0], [5.0, 30.0])], pos)
    assert defer[0][:2] == (pytest.approx(sw[0]), (0,)) and extra[0] > 0.0  # the x_max pick comes first: deferred


def test_hold_lasts_until_the_drive_on_ends_after_the_last_placement():
    """A stop is held until its last grasp, or longer where the drive to the next stop would end before its last
    placement (the next window then starts with the arms at rest); the last stop until its last grasp."""
    from dataclasses import replace

    from harvestplan.rows.clocked_replay import hold_base_s

    s = StopRecord(0.0, 0.0, 30.0, 0.0, 1, 1, 1, 25.0, ((0, 0),), (0.0,), (25.0,))
    near, far = replace(s, platform_x_m=0.6), replace(s, platform_x_m=1.2)
    assert hold_base_s([s, near], 0.2).tolist() == pytest.approx([27.0, 25.0])  # 3 s drive, placements end at 30 s
    assert hold_base_s([s, far], 0.2).tolist() == pytest.approx([25.0, 25.0])  # a 6 s drive covers them
    empty = replace(s, platform_x_m=0.6, grasp_end_s=-1.0, picks=())
    assert hold_base_s([s, empty, far], 0.2).tolist() == pytest.approx([25.0, 0.0, 25.0])  # driven through
