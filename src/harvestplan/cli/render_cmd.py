"""``harvestplan render``: an animated GIF of the arms working through a plan file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import (
    JsonOption,
    RobotOption,
    emit_json,
    files_record,
    guard_outputs,
    out_console,
    progress_bar,
    run_plan_file,
)


def render(
    plan_file: Annotated[Path, typer.Option("--plan", help="Plan file written by `harvestplan plan`.")],
    out: Annotated[Path, typer.Option(help="GIF to write.")] = Path("plan.gif"),
    scene: Annotated[Path | None, typer.Option(help="Scene the plan runs on; default: the built-in scene.")] = None,
    robot: RobotOption = "paper",
    fps: Annotated[int, typer.Option(help="Frames per second of the GIF.")] = 10,
    speedup: Annotated[float, typer.Option(help="Simulated seconds per second of animation.")] = 10.0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Animate a plan: beams, end effectors and fruits over time."""
    from harvestplan.plotting.animation import render_gif

    guard_outputs([out], force, inputs=(plan_file, scene, robot))
    from harvestplan.util.validate import check_float, check_int, check_suffix

    check_suffix(out, (".gif",), "--out")
    check_int(fps, "--fps", 1, 60)
    check_float(speedup, "--speedup", 0.0, 1e4, lo_open=True)
    rb, sc, _, _, res = run_plan_file(plan_file, robot, scene)
    with progress_bar() as progress:
        task = progress.add_task("rendering frames", total=None)
        n = render_gif(res, rb, sc, out, fps=fps, speedup=speedup,
                       progress=lambda done, total: progress.update(task, completed=done, total=total))
    if json_out:
        emit_json("files", {"files": files_record({"gif": out}), "frames": n})
    else:
        out_console.print(f"wrote {n} frames to {out}")


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(render)
