"""Commands for inputs: list planners, write a robot description, generate a scene file."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Annotated, Any

import typer

from harvestplan.cli.common import JsonOption, RobotOption, emit_json, files_record, get_robot, guard_outputs, out_console
from harvestplan.scene.families import FAMILY_NAMES, family
from harvestplan.util.validate import BadOptionError, check_num_fruits, check_seed, check_suffix

_KIND_HELP = "Scene family: " + "; ".join(f"{k} ({family(k)[1]})" for k in FAMILY_NAMES) + "."


def _planner_rows() -> list[dict[str, Any]]:
    from harvestplan.planners.registry import available_planners, planner_info

    rows = []
    for name, desc in available_planners().items():
        info = planner_info(name)
        opts = {k: (None if v is inspect.Parameter.empty else v) for k, v in info.options().items() if k != "**"}
        rows.append({"name": name, "description": desc, "extra": info.extra, "available": info.available, "options": opts})
    return rows


def planners(json_out: JsonOption = False) -> None:
    """List the registered planners, their options and the extra each needs."""
    from rich.markup import escape

    from harvestplan.util.extras import install_hint, kernel_status

    rows = _planner_rows()
    kernels = kernel_status()
    if json_out:
        emit_json("planners", {"planners": rows, "kernels": kernels})
        return
    out_console.print(escape(kernels))
    for r in rows:
        note = "" if r["available"] else f"  [yellow](needs {escape(install_hint(r['extra']))})[/]"
        opts = ", ".join(f"{k}={v}" for k, v in r["options"].items() if k not in ("runner",))
        out_console.print(f"[bold]{r['name']:>14}[/]  {escape(r['description'])}{note}")
        if opts:
            out_console.print(f"{'':>16}options: {escape(opts)}")


def robot(
    name: Annotated[str | None, typer.Argument(help="Same as --robot (kept for scripts written before --robot).",
                                               show_default=False)] = None,
    robot: RobotOption = "paper",
    out: Annotated[Path | None, typer.Option(help="Write the description as TOML here (a starting point to edit).")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Show (and validate) a robot description, or write it as an editable TOML file."""
    from harvestplan.robot.io import robot_to_dict, save_robot

    rb = get_robot(name if name is not None else robot)
    files: dict[str, Path] = {}
    if out:
        guard_outputs([out], force, inputs=(name,))
        check_suffix(out, (".toml",), "--out")
        save_robot(rb, out)
        files["robot"] = out
    if json_out:
        emit_json("robot", {"robot": robot_to_dict(rb), "num_groups": rb.num_groups, "num_arms": rb.num_arms,
                            "files": files_record(files)})
        return
    if out:
        out_console.print(f"wrote {out}")
        return
    out_console.print(f"[bold]{rb.name}[/]: {rb.num_groups} groups, {rb.num_arms} arms, d_x {rb.d_x_m} m, d_z {rb.d_z_m} m")
    for g in rb.groups:
        arms = ", ".join(f"{a.name} x[{a.x_min_m}, {a.x_max_m}]" for a in g.arms)
        out_console.print(f"  group {g.name}: z[{g.z_min_m}, {g.z_max_m}] m: {arms}")


def scene(
    out: Annotated[Path, typer.Option(help="Scene file to write (.csv or .json).")],
    num_fruits: Annotated[int, typer.Option(help="Number of fruits.")] = 25,
    kind: Annotated[str, typer.Option(help=_KIND_HELP)] = "clustered",
    robot: RobotOption = "paper",
    dynamic: Annotated[bool, typer.Option(help="Store attempts needed (p=0.2 of needing two).")] = False,
    seed: Annotated[int, typer.Option(help="Seed.")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Generate a fruit scene file from a named, seeded family (see --kind) in the robot's workspace."""
    from harvestplan.scene.io import save_scene
    from harvestplan.solver import make_scene

    guard_outputs([out], force, inputs=(robot,))
    if out.suffix.lower() not in (".csv", ".json"):
        raise BadOptionError(f"--out {out} has extension {out.suffix!r}; use .csv or .json")
    num_fruits = check_num_fruits(num_fruits, "--num-fruits")
    seed = check_seed(seed, "--seed")
    sc = make_scene(get_robot(robot), num_fruits, seed=seed, kind=kind, p_two_attempts=0.2 if dynamic else 0.0)
    save_scene(sc, out)
    if json_out:
        emit_json("files", {"files": files_record({"scene": out}), "num_fruits": sc.num_fruits})
    else:
        out_console.print(f"wrote {sc.num_fruits} fruits to {out}")


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(planners)
    app.command()(robot)
    app.command()(scene)
