"""The hostile corpus through the library's entry points: every bad call raises the project's own error with a message."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.learning.policy_files import shipped_policy_path
from harvestplan.learning.policy_io import load_policy_file, meta_digest
from harvestplan.planners.registry import get_planner
from harvestplan.planners.stop import MaxRuntime
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import FastPlanEvaluator, Plan, execute_plan
from harvestplan.sim.simulator import Simulator


@pytest.fixture(scope="module")
def world():
    """The paper robot, a 10-fruit scene, a simulator at its first decision, and a valid plan."""
    robot = load_robot("paper")
    scene = make_scene(robot, 10, np.random.default_rng(1), "uniform")
    plan = get_planner("nearest").solve(robot, scene, seed=0).plan
    return robot, scene, plan


def _sim(world):  # noqa: ANN001, ANN202
    robot, scene, _ = world
    return Simulator(robot, scene)


def _foreign_snapshot(world):  # noqa: ANN001, ANN202
    robot, scene, _ = world
    other = load_robot("apple12")
    return Simulator(other, make_scene(other, 10, np.random.default_rng(1))).snapshot()


API_CASES = {
    "decide_float_arm": lambda w: _sim(w).decide(1, 0.9),
    "decide_float_fruit": lambda w: _sim(w).decide(1.7, 0),
    "decide_string": lambda w: _sim(w).decide("1", 0),
    "decide_bool": lambda w: _sim(w).decide(True, 0),
    "decide_negative_fruit": lambda w: _sim(w).decide(-1, 0),
    "decide_big_arm": lambda w: _sim(w).decide(0, 7),
    "decide_none": lambda w: _sim(w).decide(None, 0),
    "restore_foreign_robot": lambda w: _sim(w).restore(_foreign_snapshot(w)),
    "restore_other_scene_size": lambda w: _sim(w).restore(
        Simulator(w[0], make_scene(w[0], 11, np.random.default_rng(9))).snapshot()),
    "restore_not_snapshot": lambda w: _sim(w).restore("snapshot"),
    "simulator_no_robot": lambda w: Simulator("paper", w[1]),
    "simulator_no_scene": lambda w: Simulator(w[0], np.zeros((3, 3))),
    "solve_robot_string": lambda w: get_planner("greedy").solve("paper", w[1]),
    "solve_scene_array": lambda w: get_planner("greedy").solve(w[0], np.zeros((3, 3))),
    "solve_seed_negative": lambda w: get_planner("nearest").solve(w[0], w[1], seed=-1),
    "solve_seed_float": lambda w: get_planner("nearest").solve(w[0], w[1], seed=1.5),
    "solve_budget_inf": lambda w: get_planner("lns").solve(w[0], w[1], stop=MaxRuntime(math.inf)),
    "solve_budget_nan": lambda w: get_planner("lns").solve(w[0], w[1], stop=MaxRuntime(math.nan)),
    "solve_budget_negative": lambda w: get_planner("tao-ga").solve(w[0], w[1], stop=MaxRuntime(-5)),
    "solve_budget_huge": lambda w: get_planner("cpsat").solve(w[0], w[1], stop=MaxRuntime(1e9)),
    "solve_budget_string": lambda w: get_planner("sim-ga").solve(w[0], w[1], stop=MaxRuntime("3")),
    "solve_replan_budget_inf": lambda w: get_planner("tao-ga-replan").solve(w[0], w[1], stop=MaxRuntime(math.inf)),
    "solve_online_seed": lambda w: get_planner("greedy").solve(w[0], w[1], seed=-2),
    "unknown_planner": lambda w: get_planner("nope"),
    "evaluator_no_robot": lambda w: FastPlanEvaluator(None, w[1]),
    "evaluator_plan_string": lambda w: FastPlanEvaluator(w[0], w[1]).makespan("plan"),
    "evaluator_plan_bad_fruit": lambda w: FastPlanEvaluator(w[0], w[1]).makespan(Plan.from_lists([[(99, 0)], []])),
    "evaluator_plan_bad_arm": lambda w: FastPlanEvaluator(w[0], w[1]).evaluate(Plan.from_lists([[(0, 3)], []])),
    "evaluator_arrays_float": lambda w: FastPlanEvaluator(w[0], w[1]).makespan_arrays(
        *(a.astype(float) for a in w[2].to_arrays())),
    "evaluator_arrays_shape": lambda w: FastPlanEvaluator(w[0], w[1]).makespan_arrays(
        np.zeros((1, 2), np.int64), np.zeros((1, 2), np.int64), np.zeros(1, np.int64)),
    "plan_float_id": lambda w: Plan.from_lists([[(1.7, 0)], []]),
    "plan_bool_id": lambda w: Plan.from_lists([[(1, True)], []]),
    "plan_not_pairs": lambda w: Plan.from_lists([[1, 2], []]),
    "execute_not_plan": lambda w: execute_plan(w[0], w[1], [[(0, 0)], []]),
    "execute_wrong_groups": lambda w: execute_plan(w[0], w[1], Plan.from_lists([[(0, 0)]])),
    "scene_nan": lambda w: Scene(np.array([[0.1, math.nan, 1.0]])),
    "scene_shape": lambda w: Scene(np.zeros((3, 2))),
    "scene_attempts": lambda w: Scene(np.zeros((1, 3)), attempts_needed=np.array([0])),
    "robot_unknown": lambda w: load_robot("paper3"),
}


@pytest.mark.parametrize("name", sorted(API_CASES))
def test_hostile_api_case(name, world):
    """A bad call raises a HarvestPlanError whose message names the problem (never a raw exception or a wrong answer)."""
    with pytest.raises(HarvestPlanError) as info:
        API_CASES[name](world)
    assert str(info.value).strip()


def _policy_copy(tmp_path, change):  # noqa: ANN001, ANN202
    src = shipped_policy_path()
    dst = tmp_path / "p"
    shutil.copy(src.with_suffix(".safetensors"), dst.with_suffix(".safetensors"))
    meta = json.loads(src.with_suffix(".json").read_text())
    change(meta)
    dst.with_suffix(".json").write_text(json.dumps(meta))
    return dst


def _resign(**net):  # noqa: ANN202
    def change(m):  # noqa: ANN001
        m["net"].update(net)
        m["meta_sha256"] = meta_digest(m)
    return change


POLICY_CASES = {
    "layout_edited": lambda m: m["layout"].update(n_max=m["layout"]["n_max"] + 1),
    "network_edited": lambda m: m.update(network="paper"),
    "robot_hash_edited": lambda m: m.update(robot_hash="0" * 16),
    "weights_sha_edited": lambda m: m.update(weights_sha256="0" * 64),
    "format_version_1": lambda m: m.update(format_version=1),
    "format_other": lambda m: m.update(format="pickle"),
    "huge_d_model_resigned": _resign(d_model=2048, num_layers=24),
    "negative_heads_resigned": _resign(num_heads=-1),
    "string_size_resigned": _resign(d_model="64"),
    "bool_size_resigned": _resign(num_layers=True),
}


@pytest.mark.parametrize("name", sorted(POLICY_CASES))
def test_hostile_policy_file(name, tmp_path):
    """An edited or oversized policy file is refused by load_policy_file and by the ppo planner, before any network is built."""
    stem = _policy_copy(tmp_path, POLICY_CASES[name])
    robot = load_robot("paper")
    with pytest.raises(HarvestPlanError):
        load_policy_file(stem, robot=robot)
    with pytest.raises(HarvestPlanError):
        get_planner("ppo", policy=stem).solve(robot, make_scene(robot, 5, np.random.default_rng(0)), seed=0)
