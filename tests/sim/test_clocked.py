"""Simulator.add_fruit and the ClockedSimulator of online sessions."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import InvalidDecisionError
from harvestplan.scene.scene import Scene
from harvestplan.sim.clocked import ClockedSimulator
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import invalid_status


def test_add_fruit_appends_and_can_be_picked(paper):
    """A fruit added mid-run gets the next id, is available from its appear time and is picked."""
    sim = Simulator(paper, Scene(np.array([[0.3, 0.1, 1.5]])))
    snap_before = sim.copy()
    i = sim.add_fruit([0.8, 0.1, 0.5], appear_s=0.0)
    assert i == 1 and sim.num_fruits == 2 and snap_before.num_fruits == 1
    assert sim.available_mask(sim.deciding_group).shape[0] == 2
    while not sim.done:
        f, a = np.argwhere(sim.available_mask())[0]
        sim.decide(int(f), int(a))
    assert sim.result().picked == 2


def test_add_fruit_out_of_reach_is_invalid_and_bad_input_refused(paper):
    """An unreachable detection is invalid (status 9); a NaN position is refused."""
    sim = Simulator(paper, Scene(np.zeros((0, 3))))
    i = sim.add_fruit([5.0, 0.1, 1.0])
    assert sim.status[i] == invalid_status(paper.num_arms)
    with pytest.raises(InvalidDecisionError):
        sim.add_fruit([np.nan, 0.1, 1.0])
    assert sim.num_fruits == 1


def test_clocked_turns_and_reports_reanchor(paper):
    """The robot's clock gives the turn; a later real grasp end shifts the hold, retraction and placement."""
    sim = ClockedSimulator(paper, Scene(np.array([[0.3, 0.1, 1.5], [0.5, 0.1, 1.4]])))
    assert sim.done  # nobody decides until the robot asks
    sim.set_turn(0, 2.0)
    out = sim.decide(0, 0)
    assert out.start_s >= 2.0 and sim.deciding_group == -1
    with pytest.raises(InvalidDecisionError, match="report its outcome"):
        sim.set_turn(0, 3.0)
    with pytest.raises(InvalidDecisionError):
        sim.report_attempt(1, 0, "picked", out.grasp_end_s)
    snap = sim.snapshot()
    delta = sim.report_attempt(0, 0, "failed", out.grasp_end_s + 1.5)
    assert delta == pytest.approx(1.5)
    assert sim.status[0] == 1 + paper.num_arms  # failed by Arm-1, may be retried
    sim.set_turn(0, out.grasp_end_s + 1.5)
    nxt = sim.decide(0, 0)  # the same arm again: it starts after its shifted placement
    assert nxt.start_s >= out.place_end_s + 1.5 - 1e-9
    sim.restore(snap)
    assert sim.in_flight_attempt(0) == (0, 0)


def test_unreported_grasp_holds_its_beam(paper):
    """A grasp whose predicted end has passed but is not reported holds its beam until the robot's now."""
    sim = ClockedSimulator(paper, Scene(np.array([[0.3, 0.1, 1.0], [0.3, 0.1, 0.9]])))
    sim.set_turn(0, 0.0)
    first = sim.decide(0, 0)  # upper beam down to 1.0 m
    late = first.grasp_end_s + 5.0
    sim.set_turn(1, late)  # the lower group asks; the upper grasp is still unreported
    out = sim.decide(1, 0)  # needs the upper beam pushed up: waits for its hold (until now)
    assert out.start_s >= late - 1e-9
    assert sim.copy().__class__ is Simulator


def test_add_fruits_batch_equals_one_by_one(paper):
    """add_fruits appends a batch with one copy: the same ids, arrays and run as add_fruit in a loop."""
    rng = np.random.default_rng(3)
    pts = rng.uniform([0.0, 0.05, 0.0], [1.4, 0.3, 2.2], size=(12, 3))  # some out of reach
    one, batch = (Simulator(paper, Scene(np.array([[0.3, 0.1, 1.5]]))) for _ in range(2))
    ids = [one.add_fruit(p, appear_s=1.0 + i, attempts_needed=1 + i % 2) for i, p in enumerate(pts)]
    got = batch.add_fruits(pts, appear_s=1.0 + np.arange(12), attempts_needed=1 + np.arange(12) % 2)
    assert got.tolist() == ids == list(range(1, 13))
    for a, b in zip(one.state, batch.state):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.unreachable, batch.unreachable)
    for sim in (one, batch):
        while not sim.done:
            m = sim.available_mask()
            if not m.any():
                sim.yield_turn()
                continue
            f, a = np.argwhere(m)[0]
            sim.decide(int(f), int(a))
    assert one.result().makespan_s == batch.result().makespan_s
    with pytest.raises(InvalidDecisionError, match="finite"):
        batch.add_fruits(np.array([[0.5, 0.1, 1.0], [0.5, np.inf, 1.0]]))
    assert batch.num_fruits == 13  # nothing of a refused batch was added
