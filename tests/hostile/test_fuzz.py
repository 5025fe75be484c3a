"""Hypothesis fuzzing: the file readers only ever raise the project's errors, and simulate's check rejects every mutated plan file."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvestplan.errors import HarvestPlanError, PlanError
from harvestplan.export.plan_check import check_plan
from harvestplan.export.plan_file import plan_to_dict, read_plan
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene, with_retries
from harvestplan.scene.io import load_scene

ROBOT = load_robot("paper")
SCENE = with_retries(make_scene(ROBOT, 8, np.random.default_rng(2), "uniform"), np.random.default_rng(3), 0.4)
_RES = get_planner("greedy").solve(ROBOT, SCENE, seed=0)
BASE = json.loads(json.dumps(plan_to_dict(_RES.plan, _RES.result, ROBOT, SCENE, planner="greedy")))
# metadata that a controller does not act on: changing it is neither unsafe nor inconsistent
FREE = {("created",), ("planner",), ("seed",), ("robot", "name"), ("scene", "name"), ("metrics", "planning_time_s")}
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _leaves(node: object, path: tuple = ()) -> list[tuple]:
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _leaves(v, (*path, k))] + ([path] if path else [])
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _leaves(v, (*path, i))] + ([path] if path else [])
    return [path]


def _category(path: tuple) -> str:
    return "/".join(str(p) for p in path[:3] if not isinstance(p, int))


LEAVES = [p for p in _leaves(BASE) if p[:2] not in FREE and p[:1] not in FREE]
CATEGORIES: dict[str, list[tuple]] = {}
for _p in LEAVES:
    CATEGORIES.setdefault(_category(_p), []).append(_p)


@st.composite
def mutated_plans(draw: st.DrawFn) -> tuple[dict, str]:
    """A copy of the base plan file with one field changed, removed, duplicated or retyped."""
    cat = draw(st.sampled_from(sorted(CATEGORIES)))
    path = draw(st.sampled_from(CATEGORIES[cat]))
    d = copy.deepcopy(BASE)
    parent = d
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    value = parent[key]
    ops = ["retype", "remove"]
    if isinstance(value, bool):
        ops.append("flip")
    elif isinstance(value, (int, float)):
        ops.append("shift")
    if isinstance(value, list) and value:
        ops += ["duplicate", "drop"]
    op = draw(st.sampled_from(ops))
    if op == "flip":
        parent[key] = not value
    elif op == "shift":
        mag = draw(st.floats(1e-6, 5.0))
        delta = mag * draw(st.sampled_from([-1, 1]))
        parent[key] = value + (max(1, round(delta)) if isinstance(value, int) else delta)
    elif op == "retype":
        parent[key] = draw(st.sampled_from(["x", None, [], {}, True, 1.5])) if not isinstance(value, str) else 7
    elif op == "remove":
        if isinstance(parent, dict):
            del parent[key]
        else:
            parent.pop(key)
    elif op == "duplicate":
        value.append(copy.deepcopy(value[draw(st.integers(0, len(value) - 1))]))
    else:
        value.pop(draw(st.integers(0, len(value) - 1)))
    return d, f"{op} {'.'.join(map(str, path))}"


def test_base_plan_passes():
    """The unmutated plan file passes the check (so every rejection below is the mutation's)."""
    assert check_plan(copy.deepcopy(BASE), ROBOT, SCENE)[2] == []


@SETTINGS
@given(mutated_plans())
def test_simulate_rejects_every_mutation(mutation):
    """Every unsafe or inconsistent one-field mutation of a valid plan file is rejected with a PlanError."""
    content, what = mutation
    if content == BASE:  # e.g. retyping a value to itself cannot happen, but stay exact
        return
    with pytest.raises(PlanError):
        check_plan(content, ROBOT, SCENE)
        raise AssertionError(f"accepted: {what}")


_CSV_CHARS = st.sampled_from(list("0123456789.,;-+eE \n\"#xyzm_\ufeff\t") + ["nan", "inf", "x_m", "attempts"])


@SETTINGS
@given(st.lists(_CSV_CHARS, max_size=80).map("".join))
def test_csv_reader_only_raises_scene_errors(tmp_path_factory, text):
    """Any CSV text loads as a valid scene or raises the project's SceneError, never anything else."""
    p = tmp_path_factory.mktemp("fz") / "s.csv"
    p.write_text(text, encoding="utf-8")
    try:
        sc = load_scene(p)
    except HarvestPlanError:
        return
    assert np.all(np.isfinite(sc.positions_m))


@SETTINGS
@given(st.recursive(st.none() | st.booleans() | st.floats(allow_nan=False) | st.integers() | st.text(max_size=5),
                    lambda c: st.lists(c, max_size=4) | st.dictionaries(
                        st.sampled_from(["positions_m", "attempts_needed", "observed_m", "name", "format", "q"]), c, max_size=4),
                    max_leaves=20))
def test_json_scene_reader_only_raises_scene_errors(tmp_path_factory, doc):
    """Any JSON document loads as a valid scene or raises SceneError."""
    p = tmp_path_factory.mktemp("fz") / "s.json"
    p.write_text(json.dumps(doc), encoding="utf-8")
    try:
        load_scene(p)
    except HarvestPlanError:
        pass


@SETTINGS
@given(st.binary(max_size=200))
def test_readers_refuse_random_bytes(tmp_path_factory, data):
    """Random bytes given as a scene, robot or plan file raise the project's errors only."""
    d = tmp_path_factory.mktemp("fz")
    for name, reader in (("s.csv", load_scene), ("s.json", load_scene), ("r.toml", load_robot), ("p.json", read_plan)):
        (d / name).write_bytes(data)
        try:
            reader(d / name)
        except HarvestPlanError:
            pass


_TOML = Path(__file__).parents[2] / "src/harvestplan/robot/data/paper.toml"


@SETTINGS
@given(st.data())
def test_robot_reader_on_mutated_toml(tmp_path_factory, data):
    """A robot TOML with one number or word replaced loads as a valid robot or raises RobotDescriptionError."""
    text = _TOML.read_text(encoding="utf-8")
    tokens = list(re.finditer(r"[-\w.\"]+", text))
    tok = data.draw(st.sampled_from(tokens))
    new = data.draw(st.sampled_from(["-1", "0", "nan", "inf", "true", '"x"', "[]", "{}", "1e308", "a.b.c", ""]))
    p = tmp_path_factory.mktemp("fz") / "r.toml"
    p.write_text(text[:tok.start()] + new + text[tok.end():], encoding="utf-8")
    try:
        load_robot(p)
    except HarvestPlanError:
        pass
