"""``harvestplan demo``: the main job. Every planner on the default scene and robot, a
comparison table, a Gantt chart of the arms and the end effectors' paths."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Annotated

import typer
from rich.progress import Progress
from rich.table import Table

from harvestplan.cli.common import (
    STOP_HELP,
    TIME_LIMIT_HELP,
    JsonOption,
    RobotOption,
    build_stop,
    console,
    emit_json,
    files_record,
    get_robot,
    get_scene,
    json_record,
    out_console,
    run_dir,
)
from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import PlanResult
from harvestplan.planners.registry import get_planner, usable_planners
from harvestplan.util.files import atomic_write_text
from harvestplan.util.validate import check_output_dir, check_seed

# the planners a first look compares (others: `harvestplan planners`, run with --planner NAME)
DEMO_PLANNERS: tuple[str, ...] = ("random", "nearest", "greedy", "tao-ga", "sim-ga", "lns", "best", "cpsat",
                                  "exact", "ppo", "ppo-best-of-k")
# the demo's default stop: deterministic, so two runs give the same tables and plan files
DEMO_STOP = "evaluations=60000"
CLOCK_COLUMNS = ("planning_time_s",)  # kept out of comparison.csv and summary.json (see timing.csv)


def _table(rows: list[dict], lower_bound: float | None, optimum: float | None) -> Table:
    title = "planners on the demo scene"
    if optimum is not None:
        title += f" (optimum {optimum:.1f} s, proven by exact)"
    elif lower_bound:
        title += f" (lower bound {lower_bound:.1f} s)"
    t = Table(title=title)
    for col in ("planner", "makespan s", "gap to LB", "picked", "remaining", "attempts", "energy Wh", "calc s"):
        t.add_column(col, justify="right" if col != "planner" else "left")
    for r in rows:
        gap = f"{100 * (r['makespan_s'] / lower_bound - 1):.1f} %" if lower_bound else "-"
        t.add_row(r["planner"], f"{r['makespan_s']:.1f}", gap, str(r["picked"]), str(r["remaining"]),
                  str(r["attempts"]), f"{r['energy_wh']:.1f}", f"{r['planning_time_s']:.3f}")
    return t


def _run_planners(names: list[str], asked: bool, rb, sc, seed: int, stop) -> list[PlanResult]:  # noqa: ANN001
    from harvestplan.planners.stop import fresh

    results: list[PlanResult] = []
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("planning", total=len(names))
        for name in names:
            progress.update(task, description=f"planning with {name}")
            try:
                results.append(get_planner(name).solve(rb, sc, seed=seed, stop=fresh(stop)))
            except HarvestPlanError as exc:
                if asked:  # asked for by name: a real error
                    raise
                console.print(f"skipped {name}: {exc}")
            progress.advance(task)
    return results


def _bounds(results: list[PlanResult], rb, sc) -> tuple[float | None, float | None]:  # noqa: ANN001
    """The best proven lower bound and the optimum when ``exact`` proved it (static scenes only)."""
    from harvestplan.planners.quality import analytic_lower_bound

    if sc.is_dynamic:  # the bounds assume one attempt per fruit (docs/lower_bound.md)
        return None, None
    optima = [r.info["optimum_s"] for r in results if r.info.get("optimum_s") is not None]
    lbs = [r.lower_bound_s for r in results if r.lower_bound_s is not None]
    lower_bound = max(lbs) if lbs else analytic_lower_bound(rb, sc)
    return (optima[0], optima[0]) if optima else (lower_bound, None)


def demo(
    planner: Annotated[list[str] | None, typer.Option("--planner", "-p", help="Planner(s) to run (repeatable); default: all registered.")] = None,
    scene: Annotated[Path | None, typer.Option(help="Scene file (.csv/.json); default: the built-in 25-fruit scene.")] = None,
    robot: RobotOption = "paper",
    num_fruits: Annotated[int | None, typer.Option(help="Generate a scene with this many fruits instead.")] = None,
    kind: Annotated[str, typer.Option(help="Generator for --num-fruits: uniform or clustered.")] = "clustered",
    dynamic: Annotated[bool, typer.Option(help="Fruits may need two attempts (the paper's dynamic setting).")] = False,
    seed: Annotated[int, typer.Option(help="Seed for scene generation and planners.")] = 0,
    stop: Annotated[list[str] | None, typer.Option("--stop", help=STOP_HELP + f" Default: {DEMO_STOP}.")] = None,
    time_limit: Annotated[float | None, typer.Option("--time-limit", help=TIME_LIMIT_HELP + " Replaces the default stop.")] = None,
    out: Annotated[Path, typer.Option(help="Folder under which a new run folder is created.")] = Path("harvestplan-out"),
    json_out: JsonOption = False,
) -> None:
    """Run every planner on a scene, print a comparison table, and write a Gantt chart and paths plot.

    By default every search planner stops after the same number of plan evaluations, so two
    runs write byte-identical comparison.csv, summary.json and plan files (calculation times,
    which depend on the machine, go to timing.csv only).
    """
    from harvestplan.plotting.gantt import plot_gantt
    from harvestplan.plotting.paths import plot_paths

    check_seed(seed, "--seed")
    check_output_dir(out)
    rule = build_stop(stop if (stop or time_limit is not None) else [DEMO_STOP], time_limit)
    rb = get_robot(robot)
    sc = get_scene(scene, rb, num_fruits, seed, kind, dynamic)
    usable = usable_planners()
    names = planner or [n for n in DEMO_PLANNERS if n in usable]
    results = _run_planners(names, bool(planner), rb, sc, seed, rule)
    lower_bound, optimum = _bounds(results, rb, sc)
    rows = [{"planner": r.planner, **{k: v for k, v in r.result.to_dict().items() if not isinstance(v, (tuple, dict, list))}}
            for r in results]
    best = min(results, key=lambda r: (r.result.remaining, round(r.result.makespan_s, 6), names.index(r.planner)))
    folder = run_dir(out, "demo", rb.name, f"{sc.num_fruits}fruits", f"seed{seed}")
    folder.mkdir(parents=True)
    files = _write_outputs(folder, rows, best, rb, sc, seed, {"lower_bound_s": lower_bound, "optimum_s": optimum,
                                                             "stop": repr(rule)})
    plot_gantt(best.result, rb, files["gantt"], title=f"{best.planner}: makespan {best.result.makespan_s:.1f} s")
    plot_paths(best.result, rb, sc, files["paths"], title=f"{best.planner}: end-effector paths")
    if json_out:
        record = {**_comparison(rb, sc, rows, best, lower_bound), "optimum_s": optimum, "stop": repr(rule)}
        emit_json("comparison", {**record, "files": files_record(files)})
        return
    out_console.print(f"robot [bold]{rb.name}[/] ({rb.num_arms} arms), scene [bold]{sc.name}[/] ({sc.num_fruits} fruits"
                      f"{', dynamic' if dynamic else ''}), stop {rule!r}")
    out_console.print(_table(rows, lower_bound, optimum))
    out_console.print(f"best: [bold]{best.planner}[/]\n{best.result.summary()}")
    for label, path in files.items():
        out_console.print(f"{label:>8}: {path}")


def _comparison(rb, sc, rows: list[dict], best: PlanResult, lower_bound: float | None) -> dict:  # noqa: ANN001
    """The comparison record (``harvestplan.comparison/1``, also the run folder's summary.json)."""
    return {"robot": rb.name, "scene": sc.name, "num_fruits": sc.num_fruits, "lower_bound_s": lower_bound,
            "best": best.planner, "results": rows}


def _csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _write_outputs(folder: Path, rows: list[dict], best: PlanResult, rb, sc, seed: int,  # noqa: ANN001
                   extra: dict) -> dict[str, Path]:
    """Write the run's files; comparison.csv, summary.json and the plan file hold no clock readings.

    The best plan (whichever planner made it; the plan file names it) is always ``plan_best.json``.
    """
    from harvestplan.export.plan_file import write_plan
    from harvestplan.scene.io import save_scene

    files = {"table": folder / "comparison.csv", "timing": folder / "timing.csv",
             "plan": folder / "plan_best.json", "gantt": folder / "gantt_best.png",
             "paths": folder / "paths_best.png", "summary": folder / "summary.json", "scene": folder / "scene.json"}
    steady = [{k: v for k, v in r.items() if k not in CLOCK_COLUMNS} for r in rows]
    atomic_write_text(files["table"], _csv(steady))
    atomic_write_text(files["timing"], _csv([{"planner": r["planner"], "calc_s": r["planning_time_s"]} for r in rows]))
    write_plan(files["plan"], best.plan, best.result, rb, sc, planner=best.planner, seed=seed, reproducible=True)
    save_scene(sc, files["scene"])  # the scene the plan was made on (with a dynamic run's hidden attempts)
    summary = json_record("comparison", {**_comparison(rb, sc, steady, best, extra["lower_bound_s"]),
                                         "optimum_s": extra["optimum_s"], "stop": extra["stop"]})
    atomic_write_text(files["summary"], json.dumps(summary, indent=1))
    return files


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(demo)
