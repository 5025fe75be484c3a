"""``harvestplan row`` (one orchard row, stop-and-go) and ``harvestplan sweep`` (designs x orchards)."""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

from harvestplan.cli.common import console, emit_json, get_robot, guard_outputs, out_console
from harvestplan.errors import HarvestPlanError


def _floats(text: str, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise HarvestPlanError(f"{what}: {text!r} is not a comma-separated list of numbers") from None


def _stops_csv(result) -> str:  # noqa: ANN001 - RowResult
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["platform_x_m", "arrive_s", "dwell_s", "move_s", "num_fruits", "picked", "attempts"])
    for s in result.stops:
        w.writerow([f"{s.platform_x_m:.3f}", f"{s.arrive_s:.3f}", f"{s.dwell_s:.3f}", f"{s.move_s:.3f}",
                    s.num_fruits, s.picked, s.attempts])
    return buf.getvalue()


def row(
    robot: Annotated[str, typer.Option(help="Robot: built-in name (paper, apple12), TOML file, or GxK layout (4x2).")] = "paper",
    row_file: Annotated[Path | None, typer.Option("--row", help="Row file (.csv/.json, x from the row's start); default: generate.")] = None,
    length_m: Annotated[float, typer.Option(help="Generated row: length (m).")] = 50.0,
    density: Annotated[float, typer.Option(help="Generated row: fruit per metre.")] = 100.0,
    tree_family: Annotated[str | None, typer.Option(help="Generated row: lay out each tree with this scene family.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the generated row and of the planner.")] = 0,
    planner: Annotated[str, typer.Option(help="Planner of every window (see `harvestplan planners`).")] = "greedy",
    mode: Annotated[str, typer.Option(help="Platform motion: stop-and-go or continuous.")] = "stop-and-go",
    speed: Annotated[float, typer.Option(help="Continuous: platform speed (m/s), below the arms' x speed.")] = 0.003,
    lead: Annotated[float, typer.Option(help="Continuous: share of the window over the row at time 0 (0-1).")] = 0.5,
    speed_plan: Annotated[str, typer.Option(help="Continuous with --target-share: one 'constant' speed, or a 'profile' that varies along the row with its work.")] = "constant",
    step: Annotated[float, typer.Option(help="Stop-and-go: advance by this share of the window (0 < s <= 1).")] = 1.0,
    dwell_cap: Annotated[float, typer.Option(help="Stop taking new picks after this long at a stop (s; inf: none).")] = math.inf,
    target_share: Annotated[float | None, typer.Option(help="Choose the advance rule (or the speed) for this share of reachable fruit.")] = None,
    time_budget: Annotated[float | None, typer.Option("--time-limit", help="Per-window time limit (s) of anytime planners.")] = None,
    out: Annotated[Path, typer.Option(help="Folder for row_result.json, stops.csv, row.png (and row.json).")] = Path("harvestplan-out/row"),
    save_row: Annotated[bool, typer.Option(help="Also write the row itself (row.json).")] = False,
    force: Annotated[bool, typer.Option(help="Overwrite existing output files.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print metrics as JSON on stdout.")] = False,
) -> None:
    """Run one orchard row (stop-and-go or continuous): fruit/s, share picked, arm utilisation, a plot along the row."""
    from harvestplan.experiments.rows import RowJob, job_robot
    from harvestplan.planners.registry import get_planner
    from harvestplan.rows.continuous import run_continuous
    from harvestplan.rows.plot import plot_row
    from harvestplan.rows.profiles import choose_profile
    from harvestplan.rows.tuning import choose_rule, choose_speed
    from harvestplan.rows.windows import AdvanceRule, run_stop_and_go, window_m
    from harvestplan.scene.row import orchard_row
    from harvestplan.scene.row_io import load_row
    from harvestplan.scene.row_io import save_row as write_row
    from harvestplan.util.files import atomic_write_text
    from harvestplan.util.validate import check_budget, check_output_dir, check_seed

    seed = check_seed(seed, "--seed")
    time_budget = check_budget(time_budget, "--time-limit")
    check_output_dir(out)
    files = [out / "row_result.json", out / "stops.csv", out / "row.png"] + ([out / "row.json"] if save_row else [])
    guard_outputs(files, force)
    g, sep, k = robot.partition("x")
    rb = job_robot(RowJob(robot, density)) if sep and g.isdigit() and k.isdigit() else get_robot(robot)
    rw = load_row(row_file) if row_file else orchard_row(np.random.default_rng([16, seed]), length_m=length_m,
                                                                 fruits_per_m=density, tree_family=tree_family)
    pl = get_planner(planner)
    if mode not in ("stop-and-go", "continuous"):
        raise HarvestPlanError(f"unknown mode {mode!r}; choose stop-and-go or continuous")
    if not 0.0 <= lead <= 1.0:
        raise HarvestPlanError(f"--lead must be in [0, 1] (share of the window over the row at the start), got {lead}")
    if speed_plan not in ("constant", "profile"):
        raise HarvestPlanError(f"unknown --speed-plan {speed_plan!r}; choose constant or profile")
    if speed_plan == "profile" and (mode != "continuous" or target_share is None):
        raise HarvestPlanError("--speed-plan profile is chosen for a share: use it with --mode continuous --target-share S")
    rule = AdvanceRule(step, dwell_cap)
    info: dict = {}
    replay: Any = None
    replay_clock, replay_defer = False, None
    lead_m = lead * (window_m(rb)[1] - window_m(rb)[0])
    if mode == "continuous":
        if speed_plan == "profile" and target_share is not None:
            with console.status("choosing the speed along the row on the planner's model of the row"):
                pt = choose_profile(rb, rw.public(), pl, target_share=target_share, seed=seed, lead_fraction=lead)
            speed, replay, lead_m = pt.profile, pt.replay, pt.lead_m  # type: ignore[assignment]
            replay_clock, replay_defer = pt.replay_clock, pt.replay_defer
            info["tuning"] = [asdict(c) for c in pt.candidates]
            info["profile_choice"] = {"family": pt.family, "crawl_fraction": pt.crawl_fraction, "scale": pt.scale,
                                      "floor_share": pt.floor_share, "target_share": pt.target_share}
        elif target_share is not None:
            with console.status("choosing the platform speed on the planner's model of the row"):
                sp = choose_speed(rb, rw.public(), pl, target_share=target_share, seed=seed, lead_fraction=lead)
            speed = sp.speed_mps
            info["tuning"] = [asdict(c) for c in sp.candidates]
        with console.status(f"{rw.num_fruits} fruits along {rw.length_m:g} m with {planner}"):
            res = run_continuous(rb, rw, pl, speed, seed=seed, lead_m=lead_m, replay=replay,
                                 replay_clock=replay_clock, replay_defer=replay_defer)
    elif target_share is not None:
        with console.status("choosing the advance rule on the planner's model of the row"):
            tuning = choose_rule(rb, rw.public(), pl, target_share=target_share, seed=seed, time_budget_s=time_budget)
        rule = tuning.rule
        info["tuning"] = [{**asdict(c.rule), "fruit_per_s": c.fruit_per_s, "share_of_reachable": c.share_of_reachable}
                          for c in tuning.candidates]
    if mode == "stop-and-go":
        with console.status(f"{rw.num_fruits} fruits along {rw.length_m:g} m with {planner}"):
            res = run_stop_and_go(rb, rw, pl, rule, seed=seed, time_budget_s=time_budget)
    out.mkdir(parents=True, exist_ok=True)
    data = {"robot": rb.name, "row": rw.name, "length_m": rw.length_m, **res.to_dict(), **info}
    atomic_write_text(out / "row_result.json", json.dumps(data, indent=1, default=float))
    atomic_write_text(out / "stops.csv", _stops_csv(res))
    plot_row(res, rw, out / "row.png", f"{rb.name} on {rw.name}: {res.fruit_per_s:.3f} fruit/s, "
                                       f"{100 * res.share_picked:.1f} % picked")
    if save_row:
        write_row(rw, out / "row.json")
    if json_out:
        emit_json("row-result", data)
    else:
        out_console.print(res.summary())
        if mode == "continuous":
            out_console.print(f"platform speed {res.rule['speed_mps']:.4g} m/s" + (
                f" on average ({res.rule['profile_min_mps']:.4g}-{res.rule['profile_max_mps']:.4g})" if speed_plan == "profile" else ""))
            if "profile_choice" in info:
                pc = info["profile_choice"]
                out_console.print(f"profile: {pc['family']}" + (f", creep {pc['crawl_fraction']:g} step" if pc["family"] == "dwell" else "")
                                  + f", scale {pc['scale']:.3f}; planned for {100 * max(pc['target_share'], pc['floor_share']):.1f} % "
                                  f"of reachable (stop-and-go's plan reaches {100 * pc['floor_share']:.1f} % on the model)")
        else:
            out_console.print(f"advance rule: step {res.rule['step_fraction']:g} window, dwell cap {res.rule['dwell_cap_s']:g} s")
        out_console.print(f"written to {out}/ (row_result.json, stops.csv, row.png)")


def sweep(
    out: Annotated[Path, typer.Option(help="Folder: sweep.csv, throughput_vs_arms.png, robots/, jobs.jsonl (resume cache).")] = Path("harvestplan-out/sweep"),
    designs: Annotated[str, typer.Option(help="Comma-separated GxK layouts (G beams of K arms) or robot names.")] = "2x2,4x2,2x4,6x2,3x4",
    densities: Annotated[str, typer.Option(help="Orchard densities, fruit per metre.")] = "30,60,100",
    length_m: Annotated[float, typer.Option(help="Row length (m).")] = 10.0,
    v_x: Annotated[str, typer.Option(help="Arm x-axis speeds (m/s).")] = "0.25",
    v_y: Annotated[str, typer.Option(help="Arm extension (y) speeds (m/s).")] = "0.1",
    d_x: Annotated[str, typer.Option(help="Horizontal safety distances (m).")] = "0.2",
    d_z: Annotated[str, typer.Option(help="Vertical safety distances (m).")] = "0.3",
    modes: Annotated[str, typer.Option(help="Platform modes (stop-and-go, continuous; the speed or rule is tuned).")] = "stop-and-go",
    platform_v: Annotated[str, typer.Option(help="Platform top speeds (m/s).")] = "0.5",
    planners: Annotated[str, typer.Option(help="Planners (a learned one runs where its policy fits the design).")] = "greedy",
    seeds: Annotated[int, typer.Option(help="Row layouts per combination.")] = 1,
    target_share: Annotated[float, typer.Option(help="Share of reachable fruit each design must pick.")] = 0.9,
    speed_plan: Annotated[str, typer.Option(help="Continuous motion: 'constant' (one speed) or 'profile' (the speed varies along the row with its work).")] = "constant",
    workers: Annotated[int | None, typer.Option(help="Parallel processes (default: all cores).")] = None,
    ray: Annotated[str | None, typer.Option("--ray", help="Run jobs on an existing Ray cluster at this address.")] = None,
    finished_only: Annotated[bool, typer.Option(help="Run nothing: write the table and plots from the jobs already in OUT/jobs.jsonl.")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the table as JSON on stdout.")] = False,
) -> None:
    """Run a grid of designs over orchard densities; resumable (finished jobs stay in OUT/jobs.jsonl)."""
    from harvestplan.experiments.rows import SweepGrid, run_sweep

    def names(text: str) -> tuple[str, ...]:
        return tuple(v.strip() for v in text.split(",") if v.strip())

    grid = SweepGrid(names(designs), _floats(densities, "--densities"), _floats(v_x, "--v-x"), _floats(v_y, "--v-y"), _floats(d_x, "--d-x"),
                     _floats(d_z, "--d-z"), names(modes), _floats(platform_v, "--platform-v"), names(planners),
                     float(length_m), tuple(range(seeds)), float(target_share), speed_plan)
    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=True) as progress:
        task = progress.add_task("row jobs", total=None)
        rows = run_sweep(grid, out, workers=workers, ray_address=ray, finished_only=finished_only,
                         progress=lambda done, total: progress.update(task, completed=done, total=total))
    if json_out:
        emit_json("sweep-table", {"rows": rows})
        return
    for r in rows:
        if r["skipped"]:
            out_console.print(f"{r['design']:>6} {r['density_per_m']:>5g}/m {r['planner']:<8} skipped: {r['skipped']}")
        else:
            out_console.print(f"{r['design']:>6} ({r['num_arms']:>2} arms) {r['density_per_m']:>5g}/m {r['mode']:<11} {r['planner']:<8} "
                              f"{r['fruit_per_s']:.3f} fruit/s, {100 * r['share_picked']:.1f} % picked "
                              f"({100 * r['share_of_reachable']:.1f} % of reachable)")
    out_console.print(f"table: {out / 'sweep.csv'}  plot: {out / 'throughput_vs_arms.png'}")


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(row)
    app.command()(sweep)
