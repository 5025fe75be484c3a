"""``harvestplan plan`` (scene + robot -> plan file + metrics) and ``simulate`` (run a plan file)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import (
    STOP_HELP,
    TIME_LIMIT_HELP,
    JsonOption,
    PlannerOptions,
    RobotOption,
    build_stop,
    console,
    emit_json,
    files_record,
    get_robot,
    get_scene,
    guard_outputs,
    out_console,
    planner_options,
    run_plan_file,
    warn_if_large,
)
from harvestplan.errors import PlanError
from harvestplan.util.validate import check_seed, check_suffix


def plan(
    scene: Annotated[Path | None, typer.Option(help="Scene file (.csv/.json); default: the built-in 25-fruit scene.")] = None,
    robot: RobotOption = "paper",
    planner: Annotated[str, typer.Option(help="Planner name (see `harvestplan planners`).")] = "greedy",
    option: PlannerOptions = None,
    seed: Annotated[int, typer.Option(help="Seed of the planner.")] = 0,
    stop: Annotated[list[str] | None, typer.Option("--stop", help=STOP_HELP)] = None,
    time_limit: Annotated[float | None, typer.Option("--time-limit", help=TIME_LIMIT_HELP)] = None,
    out: Annotated[Path, typer.Option(help="Plan file to write (JSON, harvestplan-plan/1).")] = Path("plan.json"),
    gantt: Annotated[Path | None, typer.Option(help="Also write a Gantt chart PNG here.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Plan a scene for a robot and write the plan file a controller can replay.

    With a deterministic ``--stop`` (iterations, evaluations, no-improvement) the plan file
    leaves out the creation time and the calculation time, so the same seed writes the same
    bytes in every process and on every machine.
    """
    from harvestplan.planners.stop import is_deterministic
    from harvestplan.solver import solve

    guard_outputs([out, gantt], force, inputs=(scene, robot))
    check_suffix(out, (".json",), "--out")
    check_suffix(gantt, (".png",), "--gantt")
    seed = check_seed(seed, "--seed")
    rule = build_stop(stop, time_limit)
    rb = get_robot(robot)
    sc = get_scene(scene, rb, None, seed, "uniform", False)
    options = planner_options(planner, option)
    warn_if_large(sc.num_fruits)
    with console.status(f"planning {sc.num_fruits} fruits with {planner}"):
        sol = solve(rb, sc, planner, seed=seed, stop=rule, **options)
    # a deterministic stop gives the same plan in every process: leave clock readings out of the file
    if sol.result.truncated:
        raise PlanError(f"planner {planner} hit the step limit ({sol.result.steps} steps) before the scene was done; "
                        "split the scene or choose another planner")
    steady = rule is not None and is_deterministic(rule)
    files = {"plan": sol.save(out, reproducible=steady)}
    if gantt:
        sol.plot_gantt(gantt)
        files["gantt"] = gantt
    if json_out:
        emit_json("plan-result", {**sol.to_dict(), "files": files_record(files)})
    else:
        out_console.print(sol.summary())
        q = sol.quality()
        if q["proven_bound_s"] is not None:
            opt = "proven optimal" if q["optimum_s"] is not None else f"gap to it {100 * q['gap']:.1f} %"
            out_console.print(f"lower bound {q['proven_bound_s']:.1f} s ({opt})")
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
