"""Fig. 3 / Sec. 3.2.3: the interval combinations of a group's two arms, and (RP, RP).

The paper lists seven combinations and says (AEG, AEG) and (RP, RP) do not occur. (AEG, AEG)
cannot: AEG holds the group's beam. (RP, RP) is a matter of timing, not of the mechanism:
RP uses only the arm's own y axis and gripper (which is why (AEG, RP) is allowed at all), so
when the first arm's retraction is longer than the sibling's whole AEG minus the 1 s by
which t_grasp exceeds t_place, both arms are in RP at once (docs/model.md, "Fig. 3").
"""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene
from harvestplan.sim.breakdown import concurrent_rp_s
from harvestplan.sim.simulator import Simulator

PAPER_SEVEN = {("AEG", "RP"), ("RP", "AEG"), ("idle", "RP"), ("RP", "idle"), ("idle", "AEG"), ("AEG", "idle"),
               ("idle", "idle")}
STAGE = {"approach": "AEG", "extend": "AEG", "grasp": "AEG", "retract": "RP", "place": "RP"}


def combinations(trace, robot) -> set[tuple[str, str]]:  # noqa: ANN001
    """Every (left arm, right arm) stage pair that some interval of some group is in."""
    seen = set()
    for g in range(robot.num_groups):
        left, right = [a for a in range(robot.num_arms) if robot.arm_group[a] == g]
        segs = {a: [(s.start_s, s.end_s, STAGE.get(s.kind, "idle")) for s in trace.segments if s.arm_id == a]
                for a in (left, right)}
        cuts = sorted({t for a in segs for s, e, _ in segs[a] for t in (s, e)})
        for lo, hi in zip(cuts, cuts[1:]):
            if hi - lo < 1e-9:
                continue
            mid = 0.5 * (lo + hi)
            state = tuple(next((k for s, e, k in segs[a] if s <= mid < e), "idle") for a in (left, right))
            seen.add(state)
    return seen


def test_rp_rp_occurs_for_a_deep_then_a_shallow_fruit():
    """Arm-1 deep (y 0.30), Arm-2 shallow (y 0.05): Arm-2's grasp ends before Arm-1's RP; both in RP for 1.5 s."""
    robot = paper_robot()
    sim = Simulator(robot, Scene(np.array([[0.5, 0.30, 1.4], [0.7, 0.05, 1.4]])))
    a = sim.decide(0, 0)  # extend 3.1 s, grasp to 6.1, retract to 9.2, place to 11.2
    b = sim.decide(1, 1)  # from 6.1: extend 0.6, grasp to 9.7, retract to 10.3, place to 12.3
    assert a.grasp_end_s == pytest.approx(6.1) and a.place_end_s == pytest.approx(11.2)
    assert b.grasp_end_s == pytest.approx(9.7) and b.place_end_s == pytest.approx(12.3)
    res = sim.result()
    assert concurrent_rp_s(res.trace) == pytest.approx(11.2 - 9.7)
    assert ("RP", "RP") in combinations(res.trace, robot)


def test_the_papers_seven_combinations_occur_and_aeg_aeg_never():
    """Over planned runs every one of the paper's seven combinations occurs, (AEG, AEG) never."""
    robot = paper_robot()
    seen: set[tuple[str, str]] = set()
    for seed in range(3):
        scene = make_scene(robot, 25, np.random.default_rng(seed))
        for planner in ("greedy", "random"):
            seen |= combinations(get_planner(planner).solve(robot, scene, seed=seed).result.trace, robot)
    assert PAPER_SEVEN <= seen
    assert ("AEG", "AEG") not in seen
    assert seen <= PAPER_SEVEN | {("RP", "RP")}
