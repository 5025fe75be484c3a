"""Continuous platform motion: the arms intercept and track moving fruit, safely."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import InvalidDecisionError
from harvestplan.robot.io import load_robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import invalid_status
from harvestplan.sim.trace import STAGES

from sim_invariants import TOL, random_robot, sample_times


def _moving_scene(robot, rng, n):  # noqa: ANN001, ANN202
    b = robot.workspace_bounds()
    pos = rng.uniform(b[:, 0], b[:, 1], (n, 3))
    pos[:, 0] = rng.uniform(b[0, 0], b[0, 1] + 2.0, n)  # some fruit still ahead of the window
    appear = np.maximum(0.0, (pos[:, 0] - b[0, 1]) / 1.0)
    return Scene(pos, appear_time_s=appear if rng.random() < 0.5 else None)


def _drive(sim: Simulator, rng: np.random.Generator) -> None:
    while not sim.done:
        choices = np.argwhere(sim.available_mask())
        f, a = choices[rng.integers(len(choices))]
        if sim.decide(int(f), int(a)).passed and not sim.done:
            sim.yield_turn()


def _check(robot, scene, sim, v):  # noqa: ANN001, ANN202
    res = sim.result()
    tr = res.trace
    A, G = robot.num_arms, robot.num_groups
    ts = sample_times(tr.event_times(), res.makespan_s, 300)
    xs = np.stack([tr.axis_position("x", a, ts) for a in range(A)])
    zs = np.stack([tr.axis_position("z", g, ts) for g in range(G)])
    off = robot.group_arm_offsets
    for a, arm in enumerate(robot.arms):
        assert np.all(xs[a] >= arm.x_min_m - TOL) and np.all(xs[a] <= arm.x_max_m + TOL), f"arm {a} leaves its reach"
    for g in range(G):
        for a in range(int(off[g]), int(off[g + 1]) - 1):
            assert (xs[a + 1] - xs[a]).min() >= robot.d_x_m - TOL, f"d_x violated between arms {a} and {a + 1}"
    for g in range(G - 1):
        assert (zs[g] - zs[g + 1]).min() >= robot.d_z_m - TOL, f"d_z violated between beams {g} and {g + 1}"
    for at in tr.attempts:  # the gripper stays on the moving fruit from the end of the approach to the grasp end
        ext = [s for s in tr.segments if s.arm_id == at.arm_id and s.fruit_id == at.fruit_id and s.kind == "extend"
               and abs(s.end_s - (at.grasp_end_s - robot.t_grasp_s)) < 1e-9][0]
        t = np.linspace(ext.start_s, at.grasp_end_s, 7)
        x = tr.axis_position("x", at.arm_id, t)
        assert np.allclose(x, scene.positions_m[at.fruit_id, 0] - v * t, atol=1e-6)
        assert at.decided_s <= at.start_s + TOL
    for a in range(A):  # x moves while extended are only the tracking ones
        ys = sorted((m for m in tr.moves if m.axis == "y" and m.entity == a), key=lambda m: m.start_s)
        for o, b in zip(ys[::2], ys[1::2]):
            for m in tr.moves:
                if m.axis == "x" and m.entity == a and m.duration_s > 0 and not m.linear:
                    assert m.end_s <= o.start_s + TOL or m.start_s >= b.end_s - TOL
        segs = sorted((s for s in tr.segments if s.arm_id == a and s.kind in STAGES), key=lambda s: s.start_s)
        assert all(q.start_s >= p.end_s - TOL for p, q in zip(segs, segs[1:]))
    st = sim.status
    assert int(np.sum((st >= 1) & (st <= A))) == res.picked


@pytest.mark.parametrize("seed", range(12))
def test_moving_fruit_is_tracked_safely(seed):
    """Random robots, scenes, speeds and decisions: reach, d_x, d_z hold; the gripper rides with its fruit."""
    rng = np.random.default_rng(1600 + seed)
    robot = load_robot("paper") if seed % 3 == 0 else random_robot(rng)
    v = float(rng.uniform(0.01, 0.5) * robot.axis_x.v_max_mps)
    scene = _moving_scene(robot, rng, int(rng.integers(5, 30)))
    sim = Simulator(robot, scene, platform_speed_mps=v, k_max=5000)
    _drive(sim, rng)
    _check(robot, scene, sim, v)


def test_fruit_that_passes_is_missed(paper):
    """A fruit already leaving the window cannot be tracked: it is invalid (missed), never picked."""
    scene = Scene(np.array([[0.05, 0.2, 1.0], [0.9, 0.2, 1.0]]))
    sim = Simulator(paper, scene, platform_speed_mps=0.05)
    _drive(sim, np.random.default_rng(0))
    st = sim.status
    assert st[0] == invalid_status(paper.num_arms) and 1 <= st[1] <= paper.num_arms


def test_too_fast_platform_is_refused(paper):
    """A platform faster than the arms' x axis cannot be tracked: a clear error."""
    with pytest.raises(InvalidDecisionError, match="platform speed"):
        Simulator(paper, Scene(np.zeros((1, 3))), platform_speed_mps=0.3)


@pytest.mark.parametrize("profile", [False, True])
def test_add_fruit_under_motion_is_a_fruit_of_the_scene(profile):
    """A fruit added during a moving run gets the reach along the travel and the leave time a scene fruit has."""
    from harvestplan.sim.platform_profile import SpeedProfile

    robot = load_robot("paper")
    speed = SpeedProfile((0.0, 40.0), (0.01, 0.004)) if profile else 0.01
    pos = np.array([[0.4, 0.1, 1.0], [1.9, 0.2, 1.1]])  # both beams reach z 1.0-1.1; the second still ahead (x > 1.2)
    appear = np.array([0.0, 60.0])
    whole = Simulator(robot, Scene(pos, appear_time_s=appear), platform_speed_mps=speed)
    grown = Simulator(robot, Scene(pos[:1], appear_time_s=appear[:1]), platform_speed_mps=speed)
    assert grown.add_fruit(pos[1], appear_s=60.0) == 1
    assert np.array_equal(grown.reach, whole.reach) and grown.reach[1].any() and not grown.unreachable[1]
    assert np.array_equal(grown.leave, whole.leave) and np.isfinite(grown.leave[1])
    for sim in (whole, grown):
        while not sim.done:
            choices = np.argwhere(sim.available_mask())
            if not len(choices) or sim.decide(int(choices[0][0]), int(choices[0][1])).passed:
                sim.yield_turn()
    assert np.array_equal(grown.status, whole.status) and grown.makespan_s == whole.makespan_s
