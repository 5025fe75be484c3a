"""simulate's plan checks and the scene warnings, through the CLI entry function."""

from __future__ import annotations

import json

import numpy as np

from harvestplan.cli.main import main
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.io import save_scene
from harvestplan.sim.plan import Plan, execute_plan


def _plan(tmp_path, capsys, n: int = 10):  # noqa: ANN001, ANN202
    robot = load_robot("paper")
    save_scene(make_scene(robot, n, np.random.default_rng(0), "uniform"), tmp_path / "s.csv")
    assert main(["plan", "--scene", str(tmp_path / "s.csv"), "--planner", "nearest", "--out", str(tmp_path / "p.json")]) == 0
    capsys.readouterr()
    return tmp_path / "s.csv", tmp_path / "p.json"


def test_foreign_scene_is_an_error_unless_accepted(tmp_path, capsys):
    """A plan for other fruit positions exits 2; --accept-foreign-scene re-simulates it with a warning."""
    scene, plan = _plan(tmp_path, capsys)
    from harvestplan.scene.io import load_scene

    sc = load_scene(scene)
    other = tmp_path / "o.csv"
    pos = sc.positions_m.copy()
    pos[:, 0] += 1e-4 * np.sign(0.6 - pos[:, 0])  # a hair toward the middle: every arm still reaches its fruits
    save_scene(sc.with_(positions_m=pos, observed_m=None), other)
    assert main(["simulate", "--plan", str(plan), "--scene", str(other)]) == 2
    assert "--accept-foreign-scene" in capsys.readouterr().err
    assert main(["simulate", "--plan", str(plan), "--scene", str(other), "--accept-foreign-scene"]) == 0
    assert "warning: plan was made for a scene with other fruit positions" in capsys.readouterr().err


def test_format_1_file_is_read_with_a_warning(tmp_path, capsys):
    """A harvestplan-plan/1 file is still simulated (queues, fingerprints, metrics checked) with a warning about its waypoints."""
    scene, plan = _plan(tmp_path, capsys)
    d = json.loads(plan.read_text())
    d["format"] = "harvestplan-plan/1"
    d.pop("motion")
    old = tmp_path / "old.json"
    old.write_text(json.dumps(d))
    assert main(["simulate", "--plan", str(old), "--scene", str(scene)]) == 0
    assert "harvestplan-plan/1 file" in capsys.readouterr().err


def test_simulate_out_writes_a_plan_that_checks(tmp_path, capsys):
    """simulate --out writes a format-2 plan that simulate accepts again."""
    scene, plan = _plan(tmp_path, capsys)
    again = tmp_path / "again.json"
    assert main(["simulate", "--plan", str(plan), "--scene", str(scene), "--out", str(again)]) == 0
    assert main(["simulate", "--plan", str(again), "--scene", str(scene)]) == 0


def test_mostly_unreachable_scene_warns(tmp_path, capsys):
    """A scene where most fruits are out of reach plans with a warning (none reachable is an error)."""
    (tmp_path / "s.csv").write_text("x_m,y_m,z_m\n0.5,0.1,1.0\n5,0.1,1.0\n6,0.1,1.0\n", encoding="utf-8")
    assert main(["plan", "--scene", str(tmp_path / "s.csv"), "--planner", "nearest", "--out", str(tmp_path / "p.json")]) == 0
    assert "warning: 2 of 3 fruits are out of the robot's reach" in capsys.readouterr().err


def test_large_scene_is_fully_simulated():
    """A 3,000-fruit scene (above the paper's 2,000-step limit) is simulated to the end, not truncated."""
    robot = load_robot("paper")
    scene = make_scene(robot, 3000, np.random.default_rng(1), "uniform")
    reach = robot.reach_matrix(scene.positions_m)
    queues: list[list[tuple[int, int]]] = [[] for _ in range(robot.num_groups)]
    for f in range(scene.num_fruits):
        a = int(np.flatnonzero(reach[f])[0])
        queues[int(robot.arm_group[a])].append((f, a))
    res = execute_plan(robot, scene, Plan.from_lists(queues), record_trace=False)
    assert not res.truncated and res.remaining == 0 and res.picked == 3000
