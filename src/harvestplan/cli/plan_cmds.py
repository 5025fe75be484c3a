"""``harvestplan plan`` (scene + robot -> plan file + metrics) and ``simulate`` (run a plan file)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import (STOP_HELP, TIME_LIMIT_HELP, build_stop, console, emit_json, get_robot, get_scene,
                                    guard_outputs, out_console, run_plan_file)


def plan(
    scene: Annotated[Path | None, typer.Option(help="Scene file (.csv/.json); default: the built-in 25-fruit scene.")] = None,
    robot: Annotated[str, typer.Option(help="Robot: built-in name (paper, apple12) or TOML file.")] = "paper",
    planner: Annotated[str, typer.Option(help="Planner name (see `harvestplan planners`).")] = "greedy",
    seed: Annotated[int, typer.Option(help="Seed of the planner.")] = 0,
    stop: Annotated[list[str] | None, typer.Option("--stop", help=STOP_HELP)] = None,
    time_limit: Annotated[float | None, typer.Option("--time-limit", help=TIME_LIMIT_HELP)] = None,
    out: Annotated[Path, typer.Option(help="Plan file to write (JSON, harvestplan-plan/1).")] = Path("plan.json"),
    gantt: Annotated[Path | None, typer.Option(help="Also write a Gantt chart PNG here.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print metrics as JSON on stdout.")] = False,
) -> None:
    """Plan a scene for a robot and write the plan file a controller can replay.

    With a deterministic ``--stop`` (iterations, evaluations, no-improvement) the plan file
    leaves out the creation time and the calculation time, so the same seed writes the same
    bytes in every process and on every machine.
    """
    from harvestplan.export.plan_file import write_plan
    from harvestplan.planners.quality import plan_quality
    from harvestplan.planners.registry import get_planner
    from harvestplan.planners.stop import is_deterministic

    guard_outputs([out] + ([gantt] if gantt else []), force)
    rule = build_stop(stop, time_limit)
    rb = get_robot(robot)
    sc = get_scene(scene, rb, None, seed, "uniform", False)
    pl = get_planner(planner)
    with console.status(f"planning {sc.num_fruits} fruits with {planner}"):
        res = pl.solve(rb, sc, seed=seed, stop=rule)
    # a deterministic stop gives the same plan in every process: leave clock readings out of the file
    steady = rule is not None and is_deterministic(rule)
    write_plan(out, res.plan, res.result, rb, sc, planner=planner, seed=seed, reproducible=steady)
    if gantt:
        from harvestplan.plotting.gantt import plot_gantt

        plot_gantt(res.result, rb, gantt)
    quality = plan_quality(res, rb, sc)
    if json_out:
        emit_json({"plan": str(out), **quality, **res.result.to_dict()})
    else:
        out_console.print(res.result.summary())
        if quality["lower_bound_s"] is not None:
            opt = "proven optimal" if quality["optimum_s"] is not None else f"gap to it {100 * quality['gap']:.1f} %"
            out_console.print(f"lower bound {quality['lower_bound_s']:.1f} s ({opt})")
        out_console.print(f"plan written to {out}")


def simulate(
    plan_file: Annotated[Path, typer.Option("--plan", help="Plan file written by `harvestplan plan`.")],
    scene: Annotated[Path | None, typer.Option(help="Scene file the plan runs on; default: the built-in scene.")] = None,
    robot: Annotated[str, typer.Option(help="Robot: built-in name or TOML file.")] = "paper",
    out: Annotated[Path | None, typer.Option(help="Write the simulated plan file (with trace) here.")] = None,
    gantt: Annotated[Path | None, typer.Option(help="Also write a Gantt chart PNG here.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print metrics as JSON on stdout.")] = False,
) -> None:
    """Execute a plan file in the simulator and report its metrics."""
    from harvestplan.export.plan_file import write_plan

    guard_outputs([p for p in (out, gantt) if p], force)
    rb, sc, pl, content, res = run_plan_file(plan_file, robot, scene)
    if out:
        write_plan(out, pl, res, rb, sc, planner=str(content.get("planner", "")), seed=int(content.get("seed", 0)))
    if gantt:
        from harvestplan.plotting.gantt import plot_gantt

        plot_gantt(res, rb, gantt)
    if json_out:
        emit_json(res.to_dict())
    else:
        out_console.print(res.summary())


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(plan)
    app.command()(simulate)
