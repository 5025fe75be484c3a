"""Replanning groups wait for events instead of finishing when their queue runs out."""

from __future__ import annotations

import numpy as np

from harvestplan.planners.registry import get_planner
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator


def _late_scene() -> Scene:
    """One fruit per group from the start, and one lower-beam fruit detected at t = 30 s."""
    pos = np.array([[0.3, 0.1, 1.8], [0.4, 0.1, 0.3], [0.5, 0.1, 0.2]])
    return Scene(pos, appear_time_s=np.array([0.0, 0.0, 30.0]))


def test_replanning_picks_a_fruit_detected_after_every_queue_ran_out(paper):
    """A fruit detected after both groups' plans ended is picked by a replanning planner, not by a fixed plan."""
    scene = _late_scene()
    fixed = get_planner("tao-ga").solve(paper, scene, seed=0).result
    replanned = get_planner("tao-ga-replan").solve(paper, scene, seed=0).result
    assert fixed.remaining == 1
    assert replanned.remaining == 0 and replanned.picked == 3
    late = [a for a in replanned.trace.attempts if a.fruit_id == 2]
    assert late and late[0].decided_s >= 30.0 - 1e-9


def test_yield_turn_sleeps_until_the_next_event(paper):
    """yield_turn moves the group's next decision to the next detection it could serve, then finishes it."""
    sim = Simulator(paper, _late_scene())
    assert sim.deciding_group == 0 and sim.now_s == 0.0
    sim.yield_turn()  # the upper group passes at t = 0; the lower group decides at the same instant
    assert sim.deciding_group == 1 and sim.now_s == 0.0
    sim.decide(1, 0)
    assert sim.deciding_group == 0 and 0.0 < sim.now_s < 1e-3  # woke just after that decision
    sim.decide(0, 0)
    while not sim.done:
        sim.yield_turn() if sim.available_mask().sum() == 0 else sim.decide(*map(int, np.argwhere(sim.available_mask())[0]))
    res = sim.result()
    assert res.picked == 3 and res.remaining == 0


def test_two_groups_that_both_yield_sleep_until_the_next_detection(paper):
    """Both groups yielding at one instant do not wake each other every microsecond: the next wake is the detection."""
    pos = np.array([[0.3, 0.1, 1.8], [0.4, 0.1, 0.3], [0.5, 0.1, 1.0]])
    sim = Simulator(paper, Scene(pos, appear_time_s=np.array([0.0, 0.0, 30.0])))
    sim.yield_turn()  # upper group, t = 0: the lower one decides at the same instant, so it wakes just after
    assert sim.deciding_group == 1 and sim.now_s == 0.0
    sim.yield_turn()  # the lower group yields too: the upper group's wake-up is no event, it sleeps to t = 30 s
    assert sim.deciding_group == 0 and 0.0 < sim.now_s < 1e-3
    sim.yield_turn()
    assert sim.now_s == 30.0 and sim.steps == 0
