"""Plan export for a controller: format, round trip, and bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harvestplan.errors import PlanError
from harvestplan.export.plan_check import check_plan
from harvestplan.export.plan_file import PLAN_FORMAT, plan_to_dict, read_plan, write_plan
from harvestplan.planners.registry import get_planner
from harvestplan.scene.generators import uniform_scene
from harvestplan.sim.plan import execute_plan


def test_round_trip_reproduces_trace(tmp_path, paper, dyn_scene25):
    """Simulating an exported plan reproduces the same trace and metrics."""
    res = get_planner("nearest").solve(paper, dyn_scene25, seed=0)
    path = tmp_path / "plan.json"
    write_plan(path, res.plan, res.result, paper, dyn_scene25, planner="nearest")
    plan, content = read_plan(path)
    again = execute_plan(paper, dyn_scene25, plan)
    assert again.trace.segments == res.result.trace.segments
    assert again.trace.moves == res.result.trace.moves
    assert again.makespan_s == res.result.makespan_s
    assert plan_to_dict(plan, again, paper, dyn_scene25, planner="nearest")["arms"] == content["arms"]


def test_file_has_timed_joint_targets(tmp_path, paper, scene25):
    """Each arm lists picks with stage boundaries, exact moves and timed (x, y, z) waypoints."""
    res = get_planner("nearest").solve(paper, scene25, seed=0)
    d = plan_to_dict(res.plan, res.result, paper, scene25)
    assert d["format"] == PLAN_FORMAT
    assert len(d["arms"]) == paper.num_arms
    picks = sum(len(a["picks"]) for a in d["arms"])
    assert picks == res.result.attempts
    for arm in d["arms"]:
        wp = arm["waypoints"]
        ts = wp["t_s"]
        assert ts == sorted(ts)
        for pick in arm["picks"]:
            kinds = [s["stage"] for s in pick["stages"] if s["stage"] != "wait"]
            assert kinds == ["approach", "extend", "grasp", "retract", "place"]
            grasp = next(s for s in pick["stages"] if s["stage"] == "grasp")
            # at the grasp the end effector is at the fruit
            k = ts.index(round(grasp["start_s"], 9))
            assert np.allclose([wp["x_m"][k], wp["y_m"][k], wp["z_m"][k]], pick["fruit_m"], atol=2e-9)


def test_bad_plan_files(tmp_path, paper, scene25):
    """Malformed or mismatched plan files raise PlanError with a clear message."""
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PlanError, match="not valid JSON"):
        read_plan(bad)
    bad.write_text(json.dumps({"format": "other"}))
    with pytest.raises(PlanError, match="harvestplan-plan/2"):
        read_plan(bad)
    res = get_planner("nearest").solve(paper, scene25, seed=0)
    good = tmp_path / "good.json"
    write_plan(good, res.plan, res.result, paper, scene25)
    _, content = read_plan(good)
    other = uniform_scene(paper, 24, np.random.default_rng(1))
    with pytest.raises(PlanError, match="24"):
        check_plan(content, paper, other)
    assert check_plan(content, paper, scene25)[2] == []


def test_file_is_compact_and_line_oriented(tmp_path, paper, scene25):
    """The written file reads back as its content, a quarter smaller than one value a line, one pick and move a line."""
    res = get_planner("nearest").solve(paper, scene25, seed=0)
    path = tmp_path / "plan.json"
    again = write_plan(path, res.plan, res.result, paper, scene25, reproducible=True)
    text = path.read_text()
    content = json.loads(json.dumps(plan_to_dict(res.plan, again, paper, scene25, reproducible=True)))
    assert json.loads(text) == content == read_plan(path)[1]
    assert len(text) < 0.75 * len(json.dumps(content, indent=1))
    lines = [line.strip().rstrip(",") for line in text.splitlines()]
    assert sum(json.loads(line).keys() == {"fruit_id", "arm_id"} for line in lines if line.startswith('{"fruit_id"')) \
        == sum(len(q) for q in content["queues"])
    assert sum(line.startswith('{"axis"') for line in lines) == sum(len(a["moves"]) for a in content["arms"])
