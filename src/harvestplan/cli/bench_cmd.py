"""``harvestplan bench``: quick speed figures on this machine (full scripts: benchmarks/)."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.table import Table

from harvestplan.cli.common import JsonOption, RobotOption, emit_json, get_robot, out_console, progress_bar
from harvestplan.util.validate import check_float, check_int


def bench(
    robot: RobotOption = "paper",
    sizes: Annotated[list[int] | None, typer.Option("--size", help="Fruit counts (repeatable).")] = None,
    planner: Annotated[list[str] | None, typer.Option("--planner", help="Also time these planners (repeatable).")] = None,
    seconds: Annotated[float, typer.Option(help="Measuring time per simulator figure.")] = 1.0,
    json_out: JsonOption = False,
) -> None:
    """Measure simulator episode rates (compiled vs reference path) and planner calculation times."""
    from harvestplan.experiments.speed import machine_line, planner_calc_s, sim_rates

    check_float(seconds, "--seconds", 0.0, 600.0, lo_open=True)
    sizes = [check_int(n, "--size", 1, 5000) for n in (sizes or [25, 50, 100, 200])]
    from harvestplan.planners.registry import get_planner

    for p in planner or []:
        get_planner(p)  # an unknown name fails before any measuring
    rb = get_robot(robot)
    sizes = sizes or [25, 50, 100, 200]
    todo = [(p, n) for p in (planner or []) for n in sizes]
    with progress_bar() as progress:
        task = progress.add_task("measuring", total=len(sizes) + len(todo))
        sim = []
        for n in sizes:
            progress.update(task, description=f"simulator, {n} fruits")
            sim.append(sim_rates(rb, n, seconds))
            progress.advance(task)
        plans = []
        for p, n in todo:
            progress.update(task, description=f"{p}, {n} fruits")
            plans.append(planner_calc_s(rb, p, n))
            progress.advance(task)
    if json_out:
        emit_json("bench", {"machine": machine_line(), "simulator": sim, "planners": plans})
        return
    out_console.print(machine_line())
    t = Table(title="simulator: one fixed random plan, whole episode, one core")
    for c in ("fruits", "episodes/s", "µs/episode", "reference episodes/s", "speed-up"):
        t.add_column(c, justify="right")
    for r in sim:
        t.add_row(str(r["num_fruits"]), f"{r['fast_eps']:.0f}", f"{r['fast_us']:.1f}", f"{r['reference_eps']:.0f}", f"{r['ratio']:.0f}x")
    out_console.print(t)
    if plans:
        t = Table(title="planners: calculation time on a seeded uniform scene")
        for c in ("planner", "fruits", "calc s", "makespan s"):
            t.add_column(c, justify="right")
        for r in plans:
            t.add_row(str(r["planner"]), str(r["num_fruits"]), f"{r['calc_s']:.3f}", f"{r['makespan_s']:.1f}")
        out_console.print(t)


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(bench)
