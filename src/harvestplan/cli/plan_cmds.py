"""``harvestplan plan`` (scene + robot -> plan file + metrics) and ``simulate`` (run a plan file)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import (
    JsonOption,
    PlannerOptions,
    RobotOption,
    console,
    emit_json,
    files_record,
    get_robot,
    get_scene,
    guard_outputs,
    out_console,
    planner_options,
    run_plan_file,
)
from harvestplan.errors import PlanError
from harvestplan.util.validate import check_budget, check_seed, check_suffix


def plan(
    scene: Annotated[Path | None, typer.Option(help="Scene file (.csv/.json); default: the built-in 25-fruit scene.")] = None,
    robot: RobotOption = "paper",
    planner: Annotated[str, typer.Option(help="Planner name (see `harvestplan planners`).")] = "greedy",
    option: PlannerOptions = None,
    seed: Annotated[int, typer.Option(help="Seed of the planner.")] = 0,
    time_budget: Annotated[float | None, typer.Option(help="Time budget (s) for anytime planners.")] = None,
    out: Annotated[Path, typer.Option(help="Plan file to write (JSON, harvestplan-plan/1).")] = Path("plan.json"),
    gantt: Annotated[Path | None, typer.Option(help="Also write a Gantt chart PNG here.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Plan a scene for a robot and write the plan file a controller can replay."""
    from harvestplan.solver import solve

    guard_outputs([out, gantt], force, inputs=(scene, robot))
    check_suffix(out, (".json",), "--out")
    check_suffix(gantt, (".png",), "--gantt")
    seed = check_seed(seed, "--seed")
    time_budget = check_budget(time_budget, "--time-budget")
    rb = get_robot(robot)
    sc = get_scene(scene, rb, None, seed, "uniform", False)
    options = planner_options(planner, option)
    with console.status(f"planning {sc.num_fruits} fruits with {planner}"):
        sol = solve(rb, sc, planner, seed=seed, time_budget_s=time_budget, **options)
    if sol.result.truncated:
        raise PlanError(f"planner {planner} hit the step limit ({sol.result.steps} steps) before the scene was done; "
                        "split the scene or choose another planner")
    files = {"plan": sol.save(out)}
    if gantt:
        sol.plot_gantt(gantt)
        files["gantt"] = gantt
    if json_out:
        emit_json("plan-result", {**sol.to_dict(), "files": files_record(files)})
    else:
        out_console.print(sol.summary())
        out_console.print(f"plan written to {out}")


def simulate(
    plan_file: Annotated[Path, typer.Option("--plan", help="Plan file written by `harvestplan plan`.")],
    scene: Annotated[Path | None, typer.Option(help="Scene file the plan runs on; default: the built-in scene.")] = None,
    robot: RobotOption = "paper",
    out: Annotated[Path | None, typer.Option(help="Write the simulated plan file (with trace) here.")] = None,
    gantt: Annotated[Path | None, typer.Option(help="Also write a Gantt chart PNG here.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    accept_foreign_scene: Annotated[bool, typer.Option(help="Re-simulate a plan made for another scene (a warning, not an error).")] = False,
    accept_foreign_robot: Annotated[bool, typer.Option(help="Re-simulate a plan made for another robot (a warning, not an error).")] = False,
    json_out: JsonOption = False,
) -> None:
    """Check a plan file as a controller would run it, re-simulate it, and report its metrics.

    Refused (exit 2): unknown fields, inexact ids, picks an arm cannot reach or that would be
    skipped, a foreign robot or scene (unless accepted), recorded metrics or timed targets that
    differ from the simulator's, waypoints whose linear replay breaks a safety distance.
    """
    from harvestplan.export.plan_file import write_plan

    guard_outputs([out, gantt], force, inputs=(plan_file, scene, robot))
    check_suffix(out, (".json",), "--out")
    check_suffix(gantt, (".png",), "--gantt")
    rb, sc, pl, content, res = run_plan_file(plan_file, robot, scene, accept_foreign_robot=accept_foreign_robot,
                                             accept_foreign_scene=accept_foreign_scene)
    files: dict[str, Path] = {}
    if out:
        write_plan(out, pl, res, rb, sc, planner=str(content.get("planner", "")), seed=int(content.get("seed", 0)))
        files["plan"] = out
    if gantt:
        from harvestplan.plotting.gantt import plot_gantt

        plot_gantt(res, rb, gantt)
        files["gantt"] = gantt
    if json_out:
        emit_json("sim-result", {"plan": str(plan_file), "robot": rb.name, "scene": sc.name, "num_fruits": sc.num_fruits,
                                 "metrics": res.to_dict(), "files": files_record(files)})
    else:
        out_console.print(res.summary())


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(plan)
    app.command()(simulate)
