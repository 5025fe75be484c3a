"""``harvestplan render``: an animated GIF of the arms working through a plan file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import console, get_robot, get_scene, guard_outputs, out_console


def render(
    plan_file: Annotated[Path, typer.Option("--plan", help="Plan file written by `harvestplan plan`.")],
    out: Annotated[Path, typer.Option(help="GIF to write.")] = Path("plan.gif"),
    scene: Annotated[Path | None, typer.Option(help="Scene the plan runs on; default: the built-in scene.")] = None,
    robot: Annotated[str, typer.Option(help="Robot: built-in name or TOML file.")] = "paper",
    fps: Annotated[int, typer.Option(help="Frames per second of the GIF.")] = 10,
    speedup: Annotated[float, typer.Option(help="Simulated seconds per second of animation.")] = 10.0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
) -> None:
    """Animate a plan: beams, end effectors and fruits over time."""
    from harvestplan.export.plan_file import check_fits, read_plan
    from harvestplan.plotting.animation import render_gif
    from harvestplan.sim.plan import execute_plan

    guard_outputs([out], force)
    if fps < 1 or speedup <= 0:
        raise typer.BadParameter("--fps must be >= 1 and --speedup > 0")
    rb = get_robot(robot)
    sc = get_scene(scene, rb, None, 0, "uniform", False)
    pl, content = read_plan(plan_file)
    for w in check_fits(content, rb, sc):
        console.print(f"warning: {w}")
    res = execute_plan(rb, sc, pl)
    with console.status("rendering frames"):
        n = render_gif(res, rb, sc, out, fps=fps, speedup=speedup)
    out_console.print(f"wrote {n} frames to {out}")


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(render)
