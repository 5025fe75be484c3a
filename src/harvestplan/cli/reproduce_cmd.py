"""``harvestplan reproduce``: the paper's Tables 2-5 and Fig. 6, plus experiments beyond it."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import JsonOption, emit_json, files_record, guard_outputs, out_console, progress_bar


def reproduce(
    out: Annotated[Path, typer.Option(help="Report folder (report.md, CSV, PNG, jobs.jsonl cache).")] = Path("harvestplan-out/reproduce"),
    quick: Annotated[bool, typer.Option(help="A few minutes: fewer runs, sizes and budgets (what CI runs).")] = False,
    workers: Annotated[int | None, typer.Option(help="Parallel processes (default: all cores).")] = None,
    ray: Annotated[str | None, typer.Option("--ray", help="Run jobs on an existing Ray cluster at this address.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite an existing report.md in the folder.")] = False,
    rerun: Annotated[list[str] | None, typer.Option(help="Run this planner's jobs again although cached (its code "
                                                    "changed; a changed policy reruns by itself); repeat for several.")] = None,
    json_out: JsonOption = False,
) -> None:
    """Run the reproduction suite and write a Markdown report with the paper's numbers beside ours.

    Interrupted runs resume: finished jobs are kept in OUT/jobs.jsonl and not run again.
    """
    from harvestplan.experiments.reproduce import reproduce as run
    from harvestplan.experiments.suite import SuiteConfig
    from harvestplan.util.validate import check_int, check_output_dir

    check_output_dir(out)
    if workers is not None:
        check_int(workers, "--workers", 1, 256)
    guard_outputs([out / "report.md"], force)
    cfg = SuiteConfig.quick() if quick else SuiteConfig.full()
    with progress_bar() as progress:
        task = progress.add_task("experiment jobs", total=None)
        path = run(out, cfg, workers=workers, ray_address=ray,
                   progress=lambda done, total: progress.update(task, completed=done, total=total),
                   command="harvestplan " + " ".join(sys.argv[1:]) if sys.argv[1:] else "harvestplan reproduce",
                   rerun=tuple(rerun or ()))
    if json_out:
        emit_json("files", {"files": files_record({"report": path})})
    else:
        out_console.print(f"report written to {path}")


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(reproduce)
