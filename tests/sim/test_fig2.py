"""Hand-worked scenes pinning the paper's Fig. 2 behaviours on the paper robot.

Timings come from the corrected eq. 3 with Table 1 speeds and a = 1 m/s^2 (every move here is
longer than 2s, so t = v/a + d/v): x moves take 0.25 + 4 d, y moves 0.1 + 10 d, z moves
0.3 + d / 0.3 seconds. Homes: Arm-1 x 0.5, Arm-2 x 0.7, Arm-3 x 0.5, Arm-4 x 0.7; beam U at
z 1.4, beam D at z 0.6. t_grasp = 3 s, t_place = 2 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.robot.io import paper_robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator

ABS = 1e-9


def _stages(trace, arm: int) -> list[tuple[str, float, float]]:  # noqa: ANN001
    return [(s.kind, s.start_s, s.end_s) for s in trace.arm_segments(arm)]


def _assert_stages(got: list[tuple[str, float, float]], want: list[tuple[str, float, float]]) -> None:
    assert [k for k, _, _ in got] == [k for k, _, _ in want]
    for (_, a, b), (_, c, d) in zip(got, want):
        assert a == pytest.approx(c, abs=ABS) and b == pytest.approx(d, abs=ABS)


def test_fig2e_sibling_approaches_while_first_arm_retracts_and_places() -> None:
    """Fig. 2e: Arm-2 approaches at 6.4 s, Arm-1's grasp end, while Arm-1 retracts and places.

    Arm-1 -> (0.3, 0.2, 1.7): approach max(x 0.2 m: 1.05, z 0.3 m: 1.3) = 1.3, extend 2.1 -> 3.4,
    grasp -> 6.4, retract -> 8.5, place -> 10.5 (eq. 5: 10.5 s). The beam is released at 6.4:
    Arm-2 -> (0.9, 0.1, 1.5): approach max(x 0.2 m: 1.05, z 0.2 m: 0.9667) = 1.05 -> 7.45,
    extend 1.1 -> 8.55, grasp -> 11.55, retract -> 12.65, place -> 14.65 = makespan.
    Holding the beam until Arm-1's placement ended would give 10.5 + 8.25 = 18.75 s.
    """
    r = paper_robot()
    scene = Scene(np.array([[0.3, 0.2, 1.7], [0.9, 0.1, 1.5]]))  # out of the lower group's reach
    sim = Simulator(r, scene)
    assert sim.deciding_group == 0 and sim.now_s == 0.0
    first = sim.decide(0, 0)
    assert first.grasp_end_s == pytest.approx(6.4, abs=ABS) and first.place_end_s == pytest.approx(10.5, abs=ABS)
    assert first.place_end_s == pytest.approx(r.pick_time_s(0.5, 1.4, scene.positions_m[0]), abs=ABS)
    assert sim.deciding_group == 0 and sim.now_s == pytest.approx(6.4, abs=ABS)  # decision at the grasp end
    second = sim.decide(1, 1)
    assert second.start_s == pytest.approx(6.4, abs=ABS) and second.wait_s == 0.0 and second.wait_cause == ""
    assert sim.done
    res = sim.result()
    _assert_stages(_stages(res.trace, 0), [("approach", 0, 1.3), ("extend", 1.3, 3.4), ("grasp", 3.4, 6.4),
                                          ("retract", 6.4, 8.5), ("place", 8.5, 10.5)])
    _assert_stages(_stages(res.trace, 1), [("approach", 6.4, 7.45), ("extend", 7.45, 8.55), ("grasp", 8.55, 11.55),
                                          ("retract", 11.55, 12.65), ("place", 12.65, 14.65)])
    assert res.makespan_s == pytest.approx(14.65, abs=ABS)
    assert res.picked == 2 and res.remaining == 0 and sim.status.tolist() == [1, 2]
    # the beam moves from 1.7 down to 1.5 during [6.4, 7.367] while Arm-1 is still retracting
    z = res.trace.axis_position("z", 0, np.array([6.4, 7.0, 6.4 + 0.3 + 0.2 / 0.3]))
    assert z[0] == pytest.approx(1.7, abs=ABS) and 1.5 < z[1] < 1.7 and z[2] == pytest.approx(1.5, abs=ABS)


def test_fig2bc_arm1_waits_for_arm4_grasp_then_arm4_yields() -> None:
    """Fig. 2b-2c: Arm-1 waits from 4.1 s to Arm-4's grasp end 6.7333 s; beam D then yields.

    U decides first (Algorithm 1): Arm-2 picks (0.7, 0.1, 1.4) at its home pose: approach 0,
    extend 1.1, grasp -> 4.1, retract -> 5.2, place -> 7.2. D: Arm-4 picks (0.7, 0.2, 1.0) in the
    overlapping zone: approach z 0.4 m = 0.3 + 4/3 = 1.63333, extend 2.1 -> 3.73333,
    grasp -> 6.73333, retract -> 8.83333, place -> 10.83333. At 4.1 s U sends Arm-1 to
    (0.5, 0.1, 0.9): beam U must go to 0.9, so beam D (at 1.0) must go down to 0.6, but D is
    held by Arm-4's AEG: Arm-1 waits 2.63333 s (other_group_aeg). At 6.73333 both start:
    Arm-1's approach z 0.5 m = 0.3 + 5/3 = 1.96667 -> 8.7, extend 1.1 -> 9.8, grasp -> 12.8,
    retract -> 13.9, place -> 15.9 = makespan; beam D is pushed 0.4 m down during
    [6.73333, 8.36667] (an 'avoid' segment of Arm-3 and Arm-4) while Arm-4 retracts.
    """
    r = paper_robot()
    scene = Scene(np.array([[0.7, 0.1, 1.4], [0.7, 0.2, 1.0], [0.5, 0.1, 0.9]]))
    sim = Simulator(r, scene)
    assert sim.deciding_group == 0
    sim.decide(0, 1)  # U: Arm-2
    assert sim.deciding_group == 1 and sim.now_s == 0.0
    arm4 = sim.decide(1, 1)  # D: Arm-4
    assert arm4.start_s == 0.0 and arm4.grasp_end_s == pytest.approx(6.4 + 1 / 3, abs=ABS)
    assert sim.deciding_group == 0 and sim.now_s == pytest.approx(4.1, abs=ABS)
    arm1 = sim.decide(2, 0)  # U: Arm-1, in the way of beam D
    t_wait_end = 0.3 + 0.4 / 0.3 + 2.1 + 3.0
    assert arm1.start_s == pytest.approx(t_wait_end, abs=ABS)
    assert arm1.wait_cause == "other_group_aeg" and arm1.wait_s == pytest.approx(t_wait_end - 4.1, abs=ABS)
    assert sim.done  # nothing left to decide: the groups only wait for outcomes
    res = sim.result()
    tr = res.trace
    _assert_stages(_stages(tr, 0), [("wait", 4.1, t_wait_end), ("approach", t_wait_end, 8.7), ("extend", 8.7, 9.8),
                                   ("grasp", 9.8, 12.8), ("retract", 12.8, 13.9), ("place", 13.9, 15.9)])
    assert tr.arm_segments(0)[0].cause == "other_group_aeg"
    _assert_stages(_stages(tr, 1), [("approach", 0, 0), ("extend", 0, 1.1), ("grasp", 1.1, 4.1),
                                   ("retract", 4.1, 5.2), ("place", 5.2, 7.2)])
    push_end = t_wait_end + 0.3 + 0.4 / 0.3
    _assert_stages(_stages(tr, 3), [("approach", 0, 0.3 + 0.4 / 0.3), ("extend", 0.3 + 0.4 / 0.3, 3.0 + 2 / 30 + 2 / 3),
                                   ("grasp", 3.0 + 2 / 30 + 2 / 3, t_wait_end), ("avoid", t_wait_end, push_end),
                                   ("retract", t_wait_end, t_wait_end + 2.1), ("place", t_wait_end + 2.1, t_wait_end + 4.1)])
    _assert_stages(_stages(tr, 2), [("avoid", t_wait_end, push_end)])
    assert all(s.cause == "other_group" for s in tr.segments if s.kind == "avoid")
    dz = [m for m in tr.moves if m.axis == "z" and m.entity == 1]
    want = [(0.0, 0.6, 1.0), (t_wait_end, 1.0, 0.6)]
    assert [(m.start_s, m.from_m, m.to_m) for m in dz] == [pytest.approx(w, abs=ABS) for w in want]
    assert res.makespan_s == pytest.approx(15.9, abs=ABS)
    assert res.wait_s == {"other_group_aeg": pytest.approx(t_wait_end - 4.1, abs=ABS)}
    assert sim.status.tolist() == [2, 4, 1]
    # the beams keep d_z at every instant of the yield
    ts = np.linspace(t_wait_end, 9.0, 200)
    gap = tr.axis_position("z", 0, ts) - tr.axis_position("z", 1, ts)
    assert gap.min() >= r.d_z_m - 1e-9 and np.all(np.diff(gap) <= 1e-12)  # shrinks monotonically to d_z


def test_arm_still_placing_starts_when_placement_ends() -> None:
    """Picking an arm that is still placing: decided at its grasp end 4.1 s, approach starts at 7.2 s.

    Arm-1 picks (0.5, 0.1, 1.4) at its home pose: extend 1.1, grasp -> 4.1, retract -> 5.2,
    place -> 7.2. Picked again for (0.5, 0.1, 1.6): approach z 0.2 m = 0.3 + 2/3 = 0.96667 ->
    8.16667, extend 1.1 -> 9.26667, grasp -> 12.26667, retract -> 13.36667, place -> 15.36667.
    """
    r = paper_robot()
    sim = Simulator(r, Scene(np.array([[0.5, 0.1, 1.4], [0.5, 0.1, 1.6]])))
    sim.decide(0, 0)
    assert sim.now_s == pytest.approx(4.1, abs=ABS)
    out = sim.decide(1, 0)
    assert out.decided_s == pytest.approx(4.1, abs=ABS) and out.start_s == pytest.approx(7.2, abs=ABS)
    assert out.wait_cause == "arm_busy" and out.wait_s == 0.0  # busy placing is not idle waiting
    t_app = 0.3 + 0.2 / 0.3
    res = sim.result()
    _assert_stages(_stages(res.trace, 0)[5:], [("approach", 7.2, 7.2 + t_app), ("extend", 7.2 + t_app, 8.3 + t_app),
                                              ("grasp", 8.3 + t_app, 11.3 + t_app), ("retract", 11.3 + t_app, 12.4 + t_app),
                                              ("place", 12.4 + t_app, 14.4 + t_app)])
    assert res.makespan_s == pytest.approx(15.0 + 1 / 30 + 1 / 3, abs=ABS)
    assert not any(s.kind == "wait" for s in res.trace.segments)
