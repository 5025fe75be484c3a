"""Helpers shared by the CLI commands: the common options, loading inputs, guarding outputs, printing.

Every command takes its shared options from the aliases here (``RobotOption``, ``JsonOption``,
``PlannerOptions``), so they are spelled and documented the same everywhere. ``--json``
output goes through :func:`emit_json`, which stamps one ``schema`` per kind of output
(``harvestplan.<kind>/1``, listed in docs/formats.md).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from datetime import datetime
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

from harvestplan import seeds
from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.robot.description import Robot
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene, with_retries
from harvestplan.scene.io import load_scene
from harvestplan.scene.scene import Scene
from harvestplan.util.validate import check_num_fruits, check_outputs, check_seed

console = Console(stderr=True)
out_console = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 120)

# the options every command spells the same way
RobotOption = Annotated[str, typer.Option("--robot", help="Robot: built-in name (paper, apple12) or a TOML file.")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print machine-readable JSON on stdout (with a 'schema' field).")]
PlannerOptions = Annotated[list[str] | None, typer.Option(
    "--option", "-o", help="Planner option key=value (repeatable), e.g. -o population=80; "
                           "`harvestplan planners --json` lists each planner's options.")]

# one schema per kind of --json output (docs/formats.md)
JSON_KINDS = ("plan-result", "sim-result", "comparison", "planners", "robot", "files", "bench", "train-result", "robot-sim-run", "serve-ready", "row-result", "sweep-table")


def progress_bar() -> Progress:
    """The progress bar of long commands (on stderr, gone when done)."""
    return Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=console, transient=True)


def planner_options(planner: str, items: list[str] | None) -> dict[str, Any]:
    """``--option key=value`` items, typed and checked against ``planner``'s parameters."""
    from harvestplan.planners.options import parse_option_strings
    from harvestplan.planners.registry import planner_info

    return parse_option_strings(planner, planner_info(planner).options(), items or [])


class OutputExistsError(HarvestPlanError):
    """An output file exists and ``--force`` was not given."""


def guard_outputs(paths: Sequence[Path | None], force: bool, inputs: tuple[Path | str | None, ...] = ()) -> None:
    """Check every output before any work starts: distinct paths (from each other and from the
    ``inputs``), writable, not a folder, and not existing unless ``force``
    (:func:`harvestplan.util.validate.check_outputs`)."""
    for p in check_outputs(paths, inputs):
        if p.exists() and not force:
            raise OutputExistsError(f"{p} already exists; pass --force to overwrite it or choose another --out")


def run_dir(base: Path, prefix: str, *parts: object) -> Path:
    """A fresh folder ``base/prefix__part__..__YYYYmmdd-HHMMSS`` (never an existing one)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    name = "__".join([prefix, *(str(p) for p in parts), stamp])
    path = base / name
    i = 1
    while path.exists():
        path = base / f"{name}-{i}"
        i += 1
    return path


def default_scene_path() -> Path:
    """The built-in 25-fruit demo scene shipped with the package (a clustered canopy)."""
    return Path(str(resources.files("harvestplan.scene").joinpath("data", "demo25.csv")))


def get_robot(robot: str) -> Robot:
    """A robot by built-in name (``paper``, ``apple12``) or TOML path."""
    return load_robot(robot)


def get_scene(scene: Path | None, robot: Robot, num_fruits: int | None, seed: int, kind: str, dynamic: bool,
              p_two_attempts: float = 0.2) -> Scene:
    """Load ``scene``, or generate ``num_fruits`` fruits, or the built-in demo scene; then optionally
    make it dynamic (each fruit needs 2 attempts with ``p_two_attempts``, Sec. 4.2.2).

    Refuses an empty scene or one no arm can reach; warns when most fruits are out of reach."""
    check_seed(seed)
    if scene is not None:
        sc = load_scene(scene)
    elif num_fruits is not None:
        sc = make_scene(robot, check_num_fruits(num_fruits, "--num-fruits"), seeds.layout_rng(seed), kind)
    else:
        sc = load_scene(default_scene_path())
    if dynamic:
        sc = with_retries(sc, seeds.retries_rng(seed), p_two_attempts)
    for w in check_scene_reach(sc, robot):
        console.print(f"warning: {w}")
    return sc


LARGE_SCENE_FRUITS = 2000
"""Above this many fruits ``plan`` warns: one plan's time grows about as the square of the count
(docs/benchmarks.md, "Session 11 (integrator)")."""


def warn_if_large(num_fruits: int) -> None:
    """Warn on stderr that a scene of ``num_fruits`` will take long to plan in one piece."""
    if num_fruits > LARGE_SCENE_FRUITS:
        console.print(f"warning: {num_fruits} fruits in one scene: planning time grows about as the square of "
                      f"the count (minutes above {LARGE_SCENE_FRUITS}); split the scene by robot stop, or run a whole "
                      "row with `harvestplan row`", soft_wrap=True)


STOP_HELP = ("Stopping rule of search planners, KEY=VALUE with KEY iterations, evaluations, runtime (s) or "
             "no-improvement; several terms (comma-separated or repeated) stop at the first met. Iteration and "
             "evaluation stops give the same plan on every machine.")
TIME_LIMIT_HELP = "Wall-clock limit (s) of search planners: the same as --stop runtime=S (combines with --stop)."


def build_stop(stop: list[str] | None, time_limit_s: float | None) -> StoppingCriterion | None:
    """The stopping rule of ``--stop`` and ``--time-limit`` (None when neither is given)."""
    from harvestplan.planners.stop import MaxRuntime, MultipleCriteria, parse_stop

    rules = [parse_stop(stop)] if stop else []
    if time_limit_s is not None:
        if not math.isfinite(time_limit_s) or time_limit_s < 0:
            raise HarvestPlanError(f"--time-limit {time_limit_s}: give a finite number of seconds >= 0")
        rules.append(MaxRuntime(time_limit_s))
    if not rules:
        return None
    return rules[0] if len(rules) == 1 else MultipleCriteria(rules)


def json_record(kind: str, data: dict[str, Any]) -> dict[str, Any]:
    """``data`` stamped with the schema of its kind (``{"schema": "harvestplan.<kind>/1", ...}``)."""
    if kind not in JSON_KINDS:
        raise ValueError(f"unknown JSON output kind {kind!r}")
    return {"schema": f"harvestplan.{kind}/1", **data}


def emit_json(kind: str, data: dict[str, Any]) -> None:
    """Print one ``--json`` record of ``kind`` on stdout (see :data:`JSON_KINDS`)."""
    sys.stdout.write(json.dumps(json_record(kind, data), indent=1, default=_json_default) + "\n")


def files_record(files: dict[str, Path]) -> dict[str, str]:
    """The ``files`` field of a JSON record: label -> path written."""
    return {k: str(v) for k, v in files.items()}


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def run_plan_file(plan_file: Path, robot: str, scene: Path | None, *, accept_foreign_robot: bool = False,  # noqa: ANN201
                  accept_foreign_scene: bool = False):  # returns (Robot, Scene, Plan, content, SimResult)
    """Load robot, scene and plan file, check the plan as a controller would run it
    (:func:`harvestplan.export.plan_check.check_plan`), and return its re-simulation."""
    from harvestplan.export.plan_check import check_plan
    from harvestplan.export.plan_file import read_plan

    rb = get_robot(robot)
    sc = get_scene(scene, rb, None, 0, "uniform", False)
    _, content = read_plan(plan_file)
    pl, res, warnings = check_plan(content, rb, sc, accept_foreign_robot=accept_foreign_robot,
                                   accept_foreign_scene=accept_foreign_scene)
    for w in warnings:
        console.print(f"warning: {w}")
    return rb, sc, pl, content, res


def check_scene_reach(scene: Scene, robot: Robot) -> list[str]:
    """What the CLI says about a scene before planning (documented in README "File formats").

    Errors (:class:`harvestplan.errors.SceneError`): the scene is empty, or no fruit is within
    any arm's reach (typically millimetres instead of metres, or another frame). Warning
    (returned): more than half of the fruits are out of reach (status 9, never planned).
    """
    from harvestplan.errors import SceneError

    n = int(scene.num_fruits)
    if n == 0:
        raise SceneError(f"scene {scene.name or ''} has no fruit; nothing to plan (check the file or the detector)")
    reachable = int(robot.reach_matrix(scene.positions_m).any(axis=1).sum())
    if reachable == 0:
        lo, hi = robot.workspace_bounds().T
        raise SceneError(f"no fruit of the scene is within reach of robot {robot.name!r} (x {lo[0]}..{hi[0]}, "
                         f"y {lo[1]}..{hi[1]}, z {lo[2]}..{hi[2]} m); are the coordinates in metres, in the robot's base frame?")
    if reachable * 2 < n:
        return [f"{n - reachable} of {n} fruits are out of the robot's reach and will not be planned; "
                "are the coordinates in metres, in the robot's base frame?"]
    return []
