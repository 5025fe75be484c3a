"""The command line, through its entry function."""

from __future__ import annotations

import json

from harvestplan.cli.main import main


def test_demo_writes_table_gantt_and_paths(tmp_path, capsys):
    """`demo` runs planners on the built-in scene and writes the comparison, Gantt and paths."""
    code = main(["demo", "--planner", "random", "--planner", "nearest", "--out", str(tmp_path), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert {r["planner"] for r in data["results"]} == {"random", "nearest"}
    assert data["results"][0]["num_fruits"] == 25 and data["schema"] == "harvestplan.comparison/1"
    for key in ("gantt", "paths", "table", "plan"):
        path = tmp_path / data["files"][key].split(str(tmp_path) + "/")[1]
        assert path.is_file() and path.stat().st_size > 0


def test_plan_then_simulate_round_trip(tmp_path, capsys):
    """`plan` writes a plan file; `simulate` executes it to the same makespan."""
    plan = tmp_path / "plan.json"
    assert main(["plan", "--planner", "nearest", "--out", str(plan), "--json"]) == 0
    planned = json.loads(capsys.readouterr().out)
    assert main(["simulate", "--plan", str(plan), "--json"]) == 0
    simulated = json.loads(capsys.readouterr().out)
    assert planned["schema"] == "harvestplan.plan-result/1" and simulated["schema"] == "harvestplan.sim-result/1"
    assert simulated["metrics"]["makespan_s"] == planned["metrics"]["makespan_s"]


def test_no_overwrite_without_force(tmp_path, capsys):
    """An existing output is not overwritten without --force: exit 2, one line, file untouched."""
    plan = tmp_path / "plan.json"
    plan.write_text("keep me")
    assert main(["plan", "--planner", "nearest", "--out", str(plan)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0]
    assert plan.read_text() == "keep me"
    assert main(["plan", "--planner", "nearest", "--out", str(plan), "--force"]) == 0
    assert plan.read_text() != "keep me"


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    """Bad scene, robot or planner: exit code 2 and a one-line error, no traceback."""
    nan = tmp_path / "nan.csv"
    nan.write_text("x,y,z\n0.1,0.1,nan\n")
    bad_robot = tmp_path / "robot.toml"
    bad_robot.write_text("name = 'x'\n[[groups]]\nname='U'\nz_min_m=1.0\nz_max_m=0.5\n[[groups.arms]]\nname='a'\nx_min_m=0\nx_max_m=1\n")
    cases = [
        ["plan", "--scene", str(nan), "--out", str(tmp_path / "p.json")],
        ["plan", "--robot", str(bad_robot), "--out", str(tmp_path / "p.json")],
        ["plan", "--planner", "nope", "--out", str(tmp_path / "p.json")],
        ["simulate", "--plan", str(tmp_path / "missing.json")],
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error:"), err
        assert "Traceback" not in err[0]
    assert not (tmp_path / "p.json").exists()


def test_robot_and_scene_commands(tmp_path, capsys):
    """`robot --out` writes an editable TOML that loads back; `scene` writes a scene file."""
    toml = tmp_path / "r.toml"
    assert main(["robot", "paper", "--out", str(toml)]) == 0
    assert main(["robot", str(toml)]) == 0
    sc = tmp_path / "s.csv"
    assert main(["scene", "--out", str(sc), "--num-fruits", "10"]) == 0
    assert len(sc.read_text().strip().splitlines()) == 11
    assert main(["plan", "--scene", str(sc), "--robot", str(toml), "--planner", "nearest", "--out", str(tmp_path / "p.json")]) == 0


def test_render_and_bench(tmp_path, capsys):
    """`render` writes an animated GIF of a plan; `bench --json` reports episode rates."""
    from PIL import Image

    plan = tmp_path / "plan.json"
    assert main(["plan", "--planner", "nearest", "--out", str(plan)]) == 0
    gif = tmp_path / "plan.gif"
    assert main(["render", "--plan", str(plan), "--out", str(gif), "--speedup", "60", "--fps", "2"]) == 0
    assert Image.open(gif).n_frames >= 2
    capsys.readouterr()
    assert main(["bench", "--size", "10", "--seconds", "0.05", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["simulator"][0]["fast_eps"] > 0 and data["schema"] == "harvestplan.bench/1"


def test_usage_errors_exit_2(capsys):
    """An unknown option or a bad value is a one-line error with exit code 2; --help exits 0."""
    assert main(["plan", "--no-such-option"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert main(["plan", "--seed", "abc"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main(["render", "--plan", "x.json", "--fps", "0"]) == 2
    assert main(["--help"]) == 0
    assert "demo" in capsys.readouterr().out


def test_demo_twice_gives_identical_files(tmp_path, capsys):
    """Two demo runs with an iteration stop write byte-identical comparison, summary and plan_best files."""
    folders = []
    for k in range(2):
        args = ["demo", "-p", "greedy", "-p", "lns", "--stop", "iterations=3",
                "--out", str(tmp_path / str(k)), "--json"]
        assert main(args) == 0
        data = json.loads(capsys.readouterr().out)
        folders.append(tmp_path / str(k) / data["files"]["plan"].split("/")[-2])
    for name in ("comparison.csv", "summary.json", "plan_best.json"):
        assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name
    assert "planning_time_s" not in (folders[0] / "comparison.csv").read_text()


def test_stop_values_are_checked(tmp_path, capsys):
    """--stop and --time-limit refuse inf, NaN and negative values with one error line and exit 2."""
    for args in (["--stop", "iterations=inf"], ["--stop", "runtime=nan"], ["--stop", "evaluations=-1"],
                 ["--time-limit", "-2"], ["--stop", "speed=3"]):
        assert main(["plan", "--planner", "lns", "--out", str(tmp_path / "p.json"), *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error:")
    assert not (tmp_path / "p.json").exists()


def test_plan_json_reports_bound_and_gap(tmp_path, capsys):
    """plan --json gives every static plan a proven bound and its gap; exact adds the optimum on a small scene."""
    scene = tmp_path / "s.csv"
    scene.write_text("x_m,y_m,z_m\n0.3,0.1,0.4\n0.8,0.15,1.0\n0.5,0.2,1.6\n0.6,0.1,0.3\n")
    assert main(["plan", "--planner", "greedy", "--scene", str(scene), "--out", str(tmp_path / "g.json"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    makespan = data["metrics"]["makespan_s"]
    assert 0 < data["proven_bound_s"] <= makespan and data["gap"] >= 0 and data["optimum_s"] is None
    assert main(["plan", "--planner", "exact", "--scene", str(scene), "--out", str(tmp_path / "e.json"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert abs(data["optimum_s"] - data["metrics"]["makespan_s"]) < 1e-9 and abs(data["gap"]) < 1e-9


def test_plan_warns_on_a_very_large_scene(tmp_path, capsys, monkeypatch):
    """`plan` warns once on stderr, naming the count and `harvestplan row`, above LARGE_SCENE_FRUITS fruits."""
    from harvestplan.cli import common

    monkeypatch.setattr(common, "LARGE_SCENE_FRUITS", 24)
    assert main(["plan", "--planner", "nearest", "--out", str(tmp_path / "p.json"), "--json"]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "25 fruits in one scene" in warnings[0] and "harvestplan row" in warnings[0]
    monkeypatch.setattr(common, "LARGE_SCENE_FRUITS", 25)
    assert main(["plan", "--planner", "nearest", "--out", str(tmp_path / "q.json"), "--json"]) == 0
    assert "warning:" not in capsys.readouterr().err
