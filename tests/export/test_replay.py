"""The reference replayer: profile replay equals the simulator's trace, linear replay keeps every safety distance."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harvestplan.export.plan_file import plan_to_dict
from harvestplan.export.replay import check_linear_safety, linear_positions, profile_positions
from harvestplan.planners.registry import get_planner
from harvestplan.planners.stop import MaxRuntime
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene, with_retries

# the planners of benchmarks/bench_planners.py (fast options) plus the online and replanning ones
BENCH_PLANNERS = {"random": None, "nearest": None, "greedy": None, "greedy-plan": None, "tao-ga": None,
                  "tao-ga-replan": None, "sim-ga": None, "lns": 0.2, "cpsat": 0.5}


def _content(robot, scene, name: str, budget: float | None) -> dict:  # noqa: ANN001
    res = get_planner(name).solve(robot, scene, seed=0, stop=None if budget is None else MaxRuntime(budget))
    return json.loads(json.dumps(plan_to_dict(res.plan, res.result, robot, scene, planner=name))), res.result


def _linear_gaps_ok(content: dict) -> list[str]:
    """An independent check of linear replay (numpy only): gaps at every waypoint time and midpoint."""
    arms, motion = content["arms"], content["motion"]
    t = np.unique(np.concatenate([a["waypoints"]["t_s"] for a in arms]))
    t = np.unique(np.concatenate([t, 0.5 * (t[1:] + t[:-1])]))
    pos = [np.stack([np.interp(t, a["waypoints"]["t_s"], a["waypoints"][k]) for k in ("x_m", "y_m", "z_m")], 1) for a in arms]
    d_x, d_z = motion["safety"]["d_x_m"], motion["safety"]["d_z_m"]
    bad = []
    groups = [g["arm_ids"] for g in motion["groups"]]
    for ids in groups:
        bad += [f"d_x {a}-{b}" for a, b in zip(ids, ids[1:]) if np.min(pos[b][:, 0] - pos[a][:, 0]) < d_x - 2e-9]
    bad += [f"d_z {u[0]}-{w[0]}" for u, w in zip(groups, groups[1:]) if np.min(pos[u[0]][:, 2] - pos[w[0]][:, 2]) < d_z - 2e-9]
    return bad


def test_profile_replay_is_the_simulators_trace(paper, dyn_scene25):
    """Replaying the moves with the file's profile and axis limits gives the trace's positions; linear replay is within the stated error."""
    content, result = _content(paper, dyn_scene25, "greedy", None)
    times = np.sort(np.random.default_rng(0).uniform(0, result.makespan_s, 400))
    err = content["motion"]["linear_replay_max_error_m"]
    assert 0 < err <= 1e-3
    for arm in range(paper.num_arms):
        truth = result.trace.ee_position(arm, times)
        assert np.allclose(profile_positions(content, arm, times), truth, atol=1e-9)
        assert np.max(np.abs(linear_positions(content, arm, times) - truth)) <= err + 2e-9


def test_each_attempt_has_its_own_stages(paper):
    """When an arm retries a fruit at once, the first attempt's stages do not hold the second's approach."""
    scene = with_retries(make_scene(paper, 20, np.random.default_rng(3)), np.random.default_rng(4), 1.0)
    content, _ = _content(paper, scene, "greedy", None)
    retried = 0
    for arm in content["arms"]:
        for pick in arm["picks"]:
            kinds = [s["stage"] for s in pick["stages"] if s["stage"] != "wait"]
            assert kinds == ["approach", "extend", "grasp", "retract", "place"]
            assert pick["stages"][-1]["end_s"] >= pick["stages"][0]["start_s"]
        fruits = [p["fruit_id"] for p in arm["picks"]]
        retried += len(fruits) - len(set(fruits))
    assert retried > 0


@pytest.mark.parametrize(("robot_name", "dynamic"), [("paper", False), ("paper", True), ("apple12", True)])
def test_linear_replay_of_benchmark_plans_keeps_safety(robot_name: str, dynamic: bool):
    """Linear replay of every benchmark planner's waypoints keeps d_x and d_z (checked without the simulator)."""
    robot = load_robot(robot_name)
    scene = make_scene(robot, 25, np.random.default_rng(10_000))
    if dynamic:
        scene = with_retries(scene, np.random.default_rng(20_000), 0.2)
    for name, budget in BENCH_PLANNERS.items():
        content, _ = _content(robot, scene, name, budget)
        assert _linear_gaps_ok(content) == [], name
        assert check_linear_safety(content) == [], name


def test_linear_replay_dense_tao_ga_100(paper):
    """The issue's case: tao-ga on a middle-dense 100-fruit scene, where the format-1 waypoints broke d_z."""
    scene = make_scene(paper, 100, np.random.default_rng(5), "clustered")
    content, _ = _content(paper, scene, "tao-ga", None)
    assert _linear_gaps_ok(content) == [] and check_linear_safety(content) == []


def test_sparse_waypoints_are_caught(paper, scene25):
    """Thinning the waypoints to format 1's (move starts and ends only, per arm) is caught when it breaks a distance or a beam's z."""
    content, _ = _content(paper, scene25, "tao-ga", None)
    for arm in content["arms"]:
        keep = sorted({0.0, *(m["start_s"] for m in arm["moves"]), *(m["start_s"] + m["duration_s"] for m in arm["moves"])})
        t = np.asarray(arm["waypoints"]["t_s"])
        idx = np.unique(np.clip(np.searchsorted(t, np.round(keep, 9)), 0, len(t) - 1))
        arm["waypoints"] = {k: [v[i] for i in idx] for k, v in arm["waypoints"].items()}
    assert any("beam" in p or "apart" in p for p in check_linear_safety(content))
