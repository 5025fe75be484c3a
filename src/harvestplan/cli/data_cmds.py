"""Commands for inputs: list planners, write a robot description, generate a scene file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from harvestplan.cli.common import emit_json, get_robot, guard_outputs, out_console
from harvestplan.scene.families import FAMILY_NAMES, family
from harvestplan.util.validate import BadOptionError, check_num_fruits, check_seed, check_suffix

_KIND_HELP = "Scene family: " + "; ".join(f"{k} ({family(k)[1]})" for k in FAMILY_NAMES) + "."


def planners(json_out: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False) -> None:
    """List the registered planners."""
    from harvestplan.planners.registry import available_planners

    names = available_planners()
    if json_out:
        emit_json(names)
        return
    for name, desc in names.items():
        out_console.print(f"[bold]{name:>14}[/]  {desc}")


def robot(
    name: Annotated[str, typer.Argument(help="Built-in robot (paper, apple12) or a TOML file to check.")] = "paper",
    out: Annotated[Path | None, typer.Option(help="Write the description as TOML here (a starting point to edit).")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
) -> None:
    """Show (and validate) a robot description, or write it as an editable TOML file."""
    from harvestplan.robot.io import save_robot

    rb = get_robot(name)
    if out:
        guard_outputs([out], force, inputs=(name,))
        check_suffix(out, (".toml",), "--out")
        save_robot(rb, out)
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
    robot: Annotated[str, typer.Option(help="Robot whose workspace the fruits fill.")] = "paper",
    dynamic: Annotated[bool, typer.Option(help="Store attempts needed (p=0.2 of needing two).")] = False,
    seed: Annotated[int, typer.Option(help="Seed.")] = 0,
    force: Annotated[bool, typer.Option(help="Overwrite an existing file.")] = False,
) -> None:
    """Generate a fruit scene file from a named, seeded family (see --kind)."""
    from harvestplan.scene.generators import make_scene, with_retries
    from harvestplan.scene.io import save_scene

    guard_outputs([out], force, inputs=(robot,))
    if out.suffix.lower() not in (".csv", ".json"):
        raise BadOptionError(f"--out {out} has extension {out.suffix!r}; use .csv or .json")
    num_fruits = check_num_fruits(num_fruits, "--num-fruits")
    seed = check_seed(seed, "--seed")
    rb = get_robot(robot)
    sc = make_scene(rb, num_fruits, np.random.default_rng(seed), kind)
    if dynamic:
        sc = with_retries(sc, np.random.default_rng([seed, 1]))
    save_scene(sc, out)
    out_console.print(f"wrote {sc.num_fruits} fruits to {out}")


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(planners)
    app.command()(robot)
    app.command()(scene)
