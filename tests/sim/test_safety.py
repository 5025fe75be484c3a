"""Property tests: thousands of random decision sequences keep every coupling invariant.

For random scenes (uniform, clustered, some fruit out of reach, static and dynamic) on the
paper robot, the 12-arm robot and random valid robots (1-4 groups, 1-3 arms per group),
random valid decisions mixed with arbitrary ones (mostly passes) are driven to the end, and
the trace is checked at every event and on a fine grid (``sim_invariants.check_trace``):
d_x between neighbouring arms of a group, d_z between neighbouring beams, no two AEG of a
group overlapping, continuous beam heights and arm positions, no x motion while extended,
reach ranges respected, the end effector at the fruit while grasping, and every fruit
accounted for (picked + remaining + invalid = n).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.sim.plan import execute_plan
from harvestplan.sim.simulator import Simulator

from sim_invariants import check_accounting, check_trace, drive_random, random_plan, random_scene, robot_for

seeds = st.integers(0, 2**32 - 1)


@pytest.mark.parametrize(("kind", "examples"), [("paper", 250), ("apple12", 120), ("random", 250)])
def test_random_decisions_keep_every_invariant(kind: str, examples: int) -> None:
    """Random decision sequences never break safety distances, AEG exclusivity or accounting."""

    @settings(max_examples=examples, deadline=None, database=None)
    @given(seed=seeds)
    def run(seed: int) -> None:
        rng = np.random.default_rng(seed)
        robot = robot_for(kind, rng)
        scene = random_scene(robot, rng, max_fruits=30)
        sim = Simulator(robot, scene)
        drive_random(sim, rng, p_pass=float(rng.uniform(0.0, 0.4)))
        res = sim.result()
        check_accounting(sim, res, driven=True)
        check_trace(robot, scene, res)

    run()


@settings(max_examples=1000, deadline=None, database=None)
@given(seed=seeds, kind=st.sampled_from(["paper", "apple12", "random"]))
def test_event_invariants_on_many_sequences(seed: int, kind: str) -> None:
    """A thousand more sequences (some groups finishing early), checked at the events only."""
    rng = np.random.default_rng(seed)
    robot = robot_for(kind, rng)
    scene = random_scene(robot, rng, max_fruits=20)
    sim = Simulator(robot, scene, k_max=int(rng.integers(5, 2000)))
    drive_random(sim, rng, p_pass=0.2, p_finish=0.03)
    res = sim.result()
    check_accounting(sim, res, driven=False)
    check_trace(robot, scene, res, grid=False)


@settings(max_examples=200, deadline=None, database=None)
@given(seed=seeds, kind=st.sampled_from(["paper", "apple12", "random"]))
def test_fixed_plans_keep_every_invariant(seed: int, kind: str) -> None:
    """Random fixed plans executed by execute_plan keep the invariants too."""
    rng = np.random.default_rng(seed)
    robot = robot_for(kind, rng)
    scene = random_scene(robot, rng, max_fruits=30)
    res = execute_plan(robot, scene, random_plan(robot, scene, rng))
    assert res.picked + res.remaining + res.invalid == scene.num_fruits
    check_trace(robot, scene, res)


def test_stacked_pending_beam_motions_regression() -> None:
    """A beam with two pending motions (its own approach, then a push) is waited for by its neighbour.

    Found by the property test on apple12 (seed 652 of the exploratory sweep): group 2 had
    committed an approach 1.72 -> 2.27 m starting later, and a push back to 1.995 m after it;
    group 3 checked only the push's swept range and rose to 1.66 m while group 2 was still at
    1.72 m (gap 0.06 m < d_z = 0.3 m). The kernel now keeps the hull of all pending motions.
    """
    for seed in (652, 679, 778, 1045, 1261):
        rng = np.random.default_rng(seed)
        kind = ["paper", "apple12", "random"][seed % 3]
        robot = robot_for(kind, rng)
        scene = random_scene(robot, rng, max_fruits=40)
        sim = Simulator(robot, scene)
        drive_random(sim, rng, p_finish=0.02 if seed % 5 == 0 else 0.0)
        check_trace(robot, scene, sim.result())
