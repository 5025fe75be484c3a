"""CLI conventions: --version, one JSON shape per kind with a schema, --option, --robot, file modes."""

from __future__ import annotations

import json
import os
import stat

import pytest

from harvestplan import __version__
from harvestplan.cli.common import JSON_KINDS
from harvestplan.cli.main import main


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_version(capsys):
    """--version prints the package version, then whether the kernels are compiled, and exits 0."""
    assert main(["--version"]) == 0
    first, second = capsys.readouterr().out.strip().splitlines()
    assert first == f"harvestplan {__version__}"
    assert second.startswith(("kernels compiled with numba ", "kernels interpreted ("))


def test_every_command_has_json_with_a_schema(tmp_path, capsys):
    """Each command's --json record carries schema harvestplan.<kind>/1 of a known kind."""
    plan = tmp_path / "plan.json"
    runs = {
        "plan-result": ["plan", "--planner", "nearest", "--out", str(plan), "--json"],
        "sim-result": ["simulate", "--plan", str(plan), "--json"],
        "planners": ["planners", "--json"],
        "robot": ["robot", "--robot", "apple12", "--json"],
        "files": ["scene", "--out", str(tmp_path / "s.csv"), "--num-fruits", "5", "--json"],
    }
    for kind, argv in runs.items():
        assert main(argv) == 0, argv
        data = _json(capsys)
        assert data["schema"] == f"harvestplan.{kind}/1" and kind in JSON_KINDS
    assert main(["render", "--plan", str(plan), "--out", str(tmp_path / "p.gif"), "--speedup", "80", "--fps", "1",
                 "--json"]) == 0
    assert _json(capsys)["files"]["gif"] == str(tmp_path / "p.gif")
    import typer.main

    from harvestplan.cli.main import app

    commands = typer.main.get_command(app).commands
    assert {"plan", "simulate", "demo", "render", "bench", "robot", "scene", "planners", "reproduce", "train"} <= set(commands)
    for name, cmd in commands.items():
        assert any(p.name == "json_out" for p in cmd.params), f"{name} has no --json"


def test_option_is_typed_and_validated(tmp_path, capsys):
    """--option key=value reaches the planner typed; an unknown key or bad value is a one-line error."""
    out = tmp_path / "p.json"
    assert main(["plan", "--planner", "tao-ga", "-o", "population=12", "-o", "iterations=20", "--out", str(out),
                 "--json"]) == 0
    assert _json(capsys)["options"] == {"population": 12, "iterations": 20}
    assert main(["plan", "--planner", "tao-ga", "-o", "populaton=12", "--out", str(tmp_path / "q.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "populaton" in err[0] and "population" in err[0]
    assert main(["plan", "--planner", "tao-ga", "-o", "population=many", "--out", str(tmp_path / "q.json")]) == 2
    assert "must be int" in capsys.readouterr().err
    assert main(["plan", "--planner", "greedy", "-o", "lookahead", "--out", str(tmp_path / "q.json")]) == 2
    assert "key=value" in capsys.readouterr().err
    assert not (tmp_path / "q.json").exists()


def test_robot_command_takes_robot_option_and_old_positional(tmp_path, capsys):
    """`robot --robot NAME` and the older `robot NAME` show the same description."""
    assert main(["robot", "--robot", "apple12", "--json"]) == 0
    new = _json(capsys)
    assert main(["robot", "apple12", "--json"]) == 0
    assert _json(capsys) == new and new["num_arms"] == 12


def test_cli_outputs_are_readable_by_others_under_umask_022(tmp_path, capsys):
    """Every file the CLI writes (plan, Gantt, scene, robot, GIF, demo folder) is group/other readable."""
    old = os.umask(0o022)
    try:
        plan = tmp_path / "plan.json"
        assert main(["plan", "--planner", "nearest", "--out", str(plan), "--gantt", str(tmp_path / "g.png")]) == 0
        assert main(["simulate", "--plan", str(plan), "--out", str(tmp_path / "sim.json")]) == 0
        assert main(["scene", "--out", str(tmp_path / "s.json"), "--num-fruits", "5"]) == 0
        assert main(["robot", "--out", str(tmp_path / "r.toml")]) == 0
        assert main(["render", "--plan", str(plan), "--out", str(tmp_path / "p.gif"), "--speedup", "80", "--fps", "1"]) == 0
        assert main(["demo", "--planner", "random", "--out", str(tmp_path / "demo")]) == 0
    finally:
        os.umask(old)
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(files) >= 11
    for p in files:
        assert stat.S_IMODE(p.stat().st_mode) & 0o044 == 0o044, f"{p} is {oct(p.stat().st_mode)}"


@pytest.mark.parametrize("argv", [["plan", "--planner", "greedy", "-o", "k=3"], ["planners", "--nope"]])
def test_bad_options_exit_2(argv, tmp_path, capsys):
    """Unknown planner options and unknown flags exit 2 with one error line."""
    assert main([*argv, "--out", str(tmp_path / "x.json")] if argv[0] == "plan" else argv) == 2
    assert capsys.readouterr().err.startswith("error:")
