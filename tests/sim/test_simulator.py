"""The step-by-step simulator: eq. 5 timing, status codes, passes, k_max, snapshots, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.errors import InvalidDecisionError, PlanError
from harvestplan.robot.description import GroupSpec, Robot
from harvestplan.robot.io import load_robot, paper_robot
from harvestplan.scene.generators import uniform_scene, with_retries
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import Plan, execute_plan
from harvestplan.sim.simulator import Simulator

from sim_invariants import check_accounting, check_trace, drive_random, random_robot, random_scene


def _one_arm_robot(rng: np.random.Generator) -> Robot:
    r = random_robot(rng)
    g = r.groups[0]
    return Robot("one", (GroupSpec("G", g.z_min_m, g.z_max_m, (g.arms[0],), g.home_z_m),), r.axis_x, r.axis_y,
                 r.axis_z, r.d_x_m, r.d_z_m, r.y_min_m, r.y_max_m, r.t_grasp_s, r.t_place_s)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_single_arm_pick_takes_eq5_time(seed: int) -> None:
    """A lone arm with nothing in the way finishes one pick in exactly Robot.pick_time_s (eq. 5)."""
    rng = np.random.default_rng(seed)
    r = _one_arm_robot(rng)
    fruit = uniform_scene(r, 1, rng)
    res = execute_plan(r, fruit, Plan.from_lists([[(0, 0)]]))
    want = r.pick_time_s(r.arms[0].home_x, r.groups[0].home_z, fruit.positions_m[0])
    assert abs(res.makespan_s - want) <= 1e-9
    assert abs(res.pick_times_s[0][3] - want) <= 1e-9 and res.picked == 1


@pytest.mark.parametrize("arm", [0, 1, 2, 3])
def test_first_pick_of_each_paper_arm_takes_eq5_time(arm: int) -> None:
    """On the paper robot, each arm's first pick of a fruit near its home takes the eq. 5 time."""
    r = paper_robot()
    g = int(r.arm_group[arm])
    fruit = np.array([r.arms[arm].home_x + (0.05 if arm % 2 else -0.05), 0.2, r.groups[g].home_z + (0.1 if g == 0 else -0.1)])
    sim = Simulator(r, Scene(fruit[None, :]))
    assert sim.deciding_group == g  # the fruit is outside the other group's reach
    sim.decide(0, arm % 2)
    assert sim.done
    want = r.pick_time_s(r.arms[arm].home_x, r.groups[g].home_z, fruit)
    assert abs(sim.makespan_s - want) <= 1e-9 and sim.status.tolist() == [1 + arm]


def test_out_of_reach_fruits_are_invalid_and_counted() -> None:
    """Fruits no arm reaches get status 2A+1 (9 here) from the start and are counted, not an error."""
    r = paper_robot()
    scene = Scene(np.array([[0.6, 0.1, 1.0], [2.0, 0.1, 1.0], [0.6, 0.5, 1.0], [0.6, 0.1, 3.0], [-0.1, 0.1, 0.5]]))
    sim = Simulator(r, scene)
    assert sim.status.tolist() == [0, 9, 9, 9, 9]
    drive_random(sim, np.random.default_rng(0))
    res = sim.result()
    assert (res.picked, res.remaining, res.invalid, res.unreachable, res.dropped) == (1, 0, 4, 4, 0)
    assert res.picked + res.remaining + res.invalid == res.num_fruits
    empty = Simulator(r, Scene(scene.positions_m[1:]))
    assert empty.done and empty.makespan_s == 0.0 and empty.result().invalid == 4


def test_apple12_status_codes_generalise() -> None:
    """On the 12-arm robot: picked 1..12, failed 13..24, invalid 25."""
    r = load_robot("apple12")
    rng = np.random.default_rng(4)
    scene = with_retries(uniform_scene(r, 40, rng), rng, 0.5)
    scene = Scene(np.vstack([scene.positions_m, [[5.0, 0.1, 1.0]]]), np.append(scene.attempts_needed, 1))
    sim = Simulator(r, scene)
    assert sim.status[-1] == 25
    seen: set[int] = set()
    while not sim.done:
        choices = np.argwhere(sim.available_mask())
        f, a = choices[rng.integers(len(choices))]
        sim.decide(int(f), int(a))
        seen.update(int(s) for s in sim.status)
    assert seen <= set(range(26)) and any(13 <= s <= 24 for s in seen)
    assert set(sim.status.tolist()) <= set(range(1, 13)) | {25}


def test_apple12_runs_with_no_code_change() -> None:
    """The 12-arm robot runs random decisions and a fixed plan; every group picks; invariants hold."""
    r = load_robot("apple12")
    rng = np.random.default_rng(7)
    scene = uniform_scene(r, 80, rng)
    sim = Simulator(r, scene)
    drive_random(sim, rng)
    res = sim.result()
    check_accounting(sim, res, driven=True)
    check_trace(r, scene, res)
    assert res.picked == 80 - res.invalid and {int(r.arm_group[a.arm_id]) for a in res.trace.attempts} == set(range(6))
    seqs = [[] for _ in range(12)]
    for f in range(80):
        reach = np.flatnonzero(sim.reach[f])
        if len(reach):
            seqs[int(rng.choice(reach))].append(f)
    res2 = execute_plan(r, scene, Plan.from_arm_sequences(r, seqs))
    assert res2.remaining == 0 and len(res2.group_busy_s) == 6 and len(res2.arm_busy_s) == 12


def test_pass_changes_nothing_but_the_step_count() -> None:
    """An unavailable decision is a pass: same group decides again at the same time, steps + 1."""
    r = paper_robot()
    scene = Scene(np.array([[0.3, 0.1, 1.6], [1.1, 0.1, 1.6], [0.6, 0.1, 0.3]]))
    sim = Simulator(r, scene)
    sim.decide(0, 0)
    before = sim.snapshot()
    g, t, steps = sim.deciding_group, sim.now_s, sim.steps
    for fruit, arm in ((0, 0), (0, 1), (2, 1) if g == 0 else (1, 0)):  # in flight, in flight, out of this group's reach
        out = sim.decide(fruit, arm)
        assert out.passed and sim.deciding_group == g and sim.now_s == t
    assert sim.steps == steps + 3
    for a, b in zip(before.arrays[:-1], sim.snapshot().arrays[:-1]):
        assert np.array_equal(a, b)


def test_k_max_truncates() -> None:
    """Passes count toward k_max; at k_max the run is truncated, not terminated."""
    r = paper_robot()
    sim = Simulator(r, Scene(np.array([[0.3, 0.1, 1.6], [0.6, 0.1, 0.3]])), k_max=5)
    sim.decide(0, 0)
    while not sim.done:
        sim.decide(0, 0)  # fruit 0 is in flight or out of reach: always a pass
    assert sim.steps == 5 and sim.truncated and not sim.terminated and sim.result().truncated


def test_bad_decisions_raise() -> None:
    """Decisions naming a missing arm or fruit, or made after the end, raise InvalidDecisionError."""
    r = paper_robot()
    sim = Simulator(r, Scene(np.array([[0.3, 0.1, 1.6]])))
    with pytest.raises(InvalidDecisionError, match="arm index 2 does not exist"):
        sim.decide(0, 2)
    with pytest.raises(InvalidDecisionError, match="fruit index 5 out of range"):
        sim.decide(5, 0)
    sim.decide(0, 0)
    with pytest.raises(InvalidDecisionError, match="episode is over"):
        sim.decide(0, 0)
    with pytest.raises(PlanError, match="not in group 0"):
        execute_plan(r, Scene(np.array([[0.3, 0.1, 1.6]])), Plan.from_lists([[(0, 2)], []]))
    with pytest.raises(PlanError, match="scene has 1 fruits"):
        execute_plan(r, Scene(np.array([[0.3, 0.1, 1.6]])), Plan.from_lists([[(3, 0)], []]))


def test_failed_attempt_costs_full_pick_and_is_known_at_grasp_end() -> None:
    """A fruit needing 2 attempts: the first fails at its grasp end (status 1+A+arm), the retry picks it."""
    r = paper_robot()
    sim = Simulator(r, Scene(np.array([[0.5, 0.1, 1.4]]), np.array([2])))
    first = sim.decide(0, 0)
    assert sim.now_s == pytest.approx(first.grasp_end_s) and sim.status.tolist() == [5]  # 1 + 4 + arm 0
    second = sim.decide(0, 1)  # the sibling retries: Arm-2 moves onto x 0.5 and must push Arm-1 to x 0.3
    assert sim.done and sim.status.tolist() == [2]
    res = sim.result()
    assert res.attempts == 2 and [a.success for a in res.trace.attempts] == [False, True]
    assert first.place_end_s - first.start_s == pytest.approx(r.pick_time_s(0.5, 1.4, np.array([0.5, 0.1, 1.4])))
    assert second.start_s == pytest.approx(first.grasp_end_s + 1.1)  # Arm-1 must retract before it is pushed
    assert second.wait_cause == "sibling_extended"
    avoid = [sg for sg in res.trace.segments if sg.kind == "avoid"]
    assert [(sg.arm_id, sg.cause) for sg in avoid] == [(0, "sibling")] and avoid[0].start_s == second.start_s
    check_trace(r, sim.scene, res)


def test_late_detection_wakes_the_group() -> None:
    """A fruit detected at 50 s is picked after 50 s; the group sleeps until then."""
    r = paper_robot()
    sim = Simulator(r, Scene(np.array([[0.3, 0.1, 1.6]]), appear_time_s=np.array([50.0])))
    assert sim.deciding_group == 0 and sim.now_s == 50.0
    out = sim.decide(0, 0)
    assert out.start_s == 50.0 and sim.done and sim.status.tolist() == [1]


@pytest.mark.parametrize("dynamic", [False, True])
def test_same_inputs_and_seed_same_trace(dynamic: bool) -> None:
    """Two runs with the same robot, scene and seed produce identical traces and metrics."""
    for kind_seed in range(6):
        rng = np.random.default_rng(kind_seed)
        r = [paper_robot(), load_robot("apple12"), random_robot(rng)][kind_seed % 3]
        scene = random_scene(r, rng, 30, dynamic)
        runs = []
        for _ in range(2):
            sim = Simulator(r, scene)
            drive_random(sim, np.random.default_rng(99 + kind_seed))
            runs.append(sim.result())
        a, b = runs
        assert a == b
        assert a.trace.segments == b.trace.segments and a.trace.moves == b.trace.moves
        assert a.trace.attempts == b.trace.attempts


def test_snapshot_restore_and_copy_replay_identically() -> None:
    """Restoring a mid-run snapshot (or continuing on a copy) and replaying gives the same trace."""
    r = paper_robot()
    rng = np.random.default_rng(1)
    scene = with_retries(uniform_scene(r, 30, rng), rng, 0.3)
    sim = Simulator(r, scene)
    for _ in range(10):
        sim.decide(*[int(v) for v in np.argwhere(sim.available_mask())[0]])
    snap, twin = sim.snapshot(), sim.copy()
    drive_random(sim, np.random.default_rng(5))
    full = sim.result()
    sim.restore(snap)
    drive_random(sim, np.random.default_rng(5))
    drive_random(twin, np.random.default_rng(5))
    for res in (sim.result(), twin.result()):
        assert res == full and res.trace.segments == full.trace.segments and res.trace.moves == full.trace.moves
    fast = sim.copy(record_trace=False)
    assert fast.trace is None and sim.trace is not None


def test_status_codes_of_the_paper_robot() -> None:
    """The invalid status is 2A + 1 (9 on the paper's 4 arms), and is_finished covers picked and invalid only."""
    from harvestplan.sim import state as ks

    assert ks.invalid_status(paper_robot().num_arms) == 9
    codes = np.arange(10)
    assert ks.is_finished(codes, 4).tolist() == [False, True, True, True, True, False, False, False, False, True]
