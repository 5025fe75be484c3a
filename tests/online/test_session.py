"""The online session: detections, reports, assignments, re-anchoring, bad events."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError, SessionError
from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import CameraExtrinsics, OnlineSession
from harvestplan.planners.registry import get_planner
from harvestplan.robot.description import Axis
from harvestplan.scene.generators import uniform_scene, with_retries


@pytest.mark.parametrize("planner", ["greedy", "nearest", "ppo", "ppo-best-of-k", "tao-ga-replan"])
def test_session_reproduces_the_planner_run(paper, planner):
    """Played through a session, each online/replanning planner gives exactly its own simulated run."""
    scene = with_retries(uniform_scene(paper, 14, np.random.default_rng(11)), np.random.default_rng(12), 0.5)
    ref = get_planner(planner).solve(paper, scene, seed=0)
    session = OnlineSession(paper, planner, seed=0)
    run = play(LocalClient(session), paper, scene)
    assert run.result.makespan_s == ref.result.makespan_s
    assert run.picks == [(a.fruit_id, a.arm_id, a.attempt_no, a.success) for a in ref.result.trace.attempts]


def test_late_detections_and_noise_are_all_handled(paper, live_scene):
    """Late, noisy detections: every fruit the robot can still pick is picked, none twice."""
    session = OnlineSession(paper, "greedy", seed=1)
    run = play(LocalClient(session), paper, live_scene)
    picked = [p[0] for p in run.picks if p[3]]
    assert len(picked) == len(set(picked)) == run.result.picked
    c = session.counts()
    assert c["fruits"] == live_scene.num_fruits and c["remaining"] == 0
    assert run.result.picked + c["invalid"] >= live_scene.num_fruits - run.result.unreachable


def test_slower_robot_gets_assignments_from_where_it_really_is(paper):
    """A robot 30% slower than the model: assignments start at the arms' real poses, after the reported times."""
    slow = replace(paper, axis_x=Axis(paper.axis_x.v_max_mps / 1.3), axis_z=Axis(paper.axis_z.v_max_mps / 1.3),
                   t_grasp_s=paper.t_grasp_s * 1.3)
    scene = with_retries(uniform_scene(paper, 20, np.random.default_rng(5)), np.random.default_rng(6), 0.3)
    session = OnlineSession(paper, "greedy", seed=0)
    run = play(LocalClient(session), slow, scene)
    assert run.result.picked == 20
    picks = [a for a in session.assignments if a.kind == "pick"]
    assert all(a.start_s >= a.decided_s - 1e-9 and a.targets[0].arm_id == a.arm_id for a in picks)
    assert run.result.makespan_s > get_planner("greedy").solve(paper, scene, seed=0).result.makespan_s
    attempts = run.result.trace.attempts
    assert len(attempts) == len(picks)
    for a, at in zip(picks, attempts):  # the first target is where the real arm is when its approach starts
        wp = a.targets[0].waypoints[0]
        real = run.result.trace.ee_position(a.arm_id, np.array([at.start_s]))[0]
        assert at.arm_id == a.arm_id and at.start_s >= a.start_s - 1e-9
        assert abs(wp.x_m - real[0]) < 1e-6 and abs(wp.z_m - real[2]) < 1e-6


def test_camera_frame_detections(paper):
    """Detections in the camera frame are moved into the base frame by the extrinsics given once."""
    cam = CameraExtrinsics.from_quaternion((0.0, 0.0, 0.7071067811865476, 0.7071067811865476), (0.5, 0.0, 1.0))
    s = OnlineSession(paper, "greedy", camera=cam)
    (i,) = s.detect([[0.2, -0.1, 0.3]], time_s=0.0, frame="camera")
    np.testing.assert_allclose(s.sim.pos[i], [0.6, 0.2, 1.3], atol=1e-12)
    with pytest.raises(SessionError, match="camera"):
        OnlineSession(paper, "greedy").detect([[0.2, 0.1, 0.3]], time_s=0.0, frame="camera")


def test_bad_events_leave_the_session_unchanged(paper):
    """Malformed or impossible events raise SessionError and change nothing."""
    s = OnlineSession(paper, "greedy", max_fruits=3)
    s.detect([[0.3, 0.1, 1.5], [0.8, 0.1, 0.5]], time_s=0.0)
    a = s.next(0, time_s=0.0)
    assert a.kind == "pick" and a.targets and a.to_dict()["targets"][0]["waypoints"][0].keys() == {"t_s", "x_m", "y_m", "z_m"}
    state = (s.sim.snapshot().arrays, s.num_fruits, len(s.reports))
    for bad in (lambda: s.detect([[np.nan, 0, 0]], time_s=1.0), lambda: s.detect([[0.1, 0.1, 1.0]] * 2, time_s=1.0),
                lambda: s.detect([[0.1, 0.1, 1.0]], time_s=-1.0), lambda: s.next(0, time_s=1.0),
                lambda: s.next(7, time_s=1.0), lambda: s.report(a.fruit_id, a.arm_id, "eaten", start_s=0, end_s=1),
                lambda: s.report(1 - a.fruit_id, a.arm_id, "picked", start_s=0, end_s=9),
                lambda: s.report(a.fruit_id, a.arm_id, "picked", start_s=5, end_s=1)):
        with pytest.raises(SessionError):
            bad()
    after = (s.sim.snapshot().arrays, s.num_fruits, len(s.reports))
    assert all(np.array_equal(x, y) for x, y in zip(state[0], after[0])) and state[1:] == after[1:]
    s.report(a.fruit_id, a.arm_id, "picked", start_s=a.start_s, end_s=a.grasp_end_s)
    assert s.counts()["picked"] == 1


def test_offline_planner_is_refused(paper):
    """A fixed-plan planner cannot follow a robot: a clear error."""
    with pytest.raises(HarvestPlanError, match="cannot follow a robot"):
        OnlineSession(paper, "tao-ga")


def test_session_start_prepares_the_planner_without_changing_decisions(paper):
    """A ppo session builds its policy runner at its start (prepare), and decides exactly as one that skips it."""
    from harvestplan.online.robot import robot_scene

    scene = robot_scene(with_retries(uniform_scene(paper, 20, np.random.default_rng(5)), np.random.default_rng(6), 0.3),
                        5, late_fraction=0.3, late_horizon_s=40.0)
    prepared = OnlineSession(paper, "ppo", seed=3)
    assert prepared.planner._runner is not None  # built before any fruit is known
    lazy = OnlineSession(paper, "ppo", seed=3)
    lazy.planner._runner = None  # as before prepare existed: built by begin in the first decision
    a, b = play(LocalClient(prepared), paper, scene), play(LocalClient(lazy), paper, scene)
    assert a.picks == b.picks and a.result.makespan_s == b.result.makespan_s
