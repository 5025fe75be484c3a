"""``harvestplan train``: PPO with self-attention and the paper's curriculum (docs/learning.md)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from harvestplan.cli.common import JsonOption, emit_json, files_record, out_console


def train(
    out: Annotated[Path, typer.Option(help="Run folder: checkpoints/, TensorBoard logs (tb/), eval.csv, config.toml.")],
    config: Annotated[Path | None, typer.Option(help="Training TOML (see docs/learning.md); default: --preset.")] = None,
    preset: Annotated[str, typer.Option(help="Preset when no --config: cpu (<= 90 min on 2 cores), paper (1e8, 1e6, "
                                             "1e8 steps), cpu-expert (expert iteration from a policy, on the scene "
                                             "families), cpu-pilot (rollout expert iteration with DAgger from a "
                                             "policy, 10-200 fruits, any robot) or paper-method (the paper's method as written, 2e7 steps; "
                                             "docs/learning.md).")] = "cpu",
    init_policy: Annotated[str | None, typer.Option(help="Start from this policy file ('shipped': the package's).")] = None,
    resume: Annotated[bool, typer.Option(help="Continue from OUT/checkpoints/last (the step count continues).")] = False,
    network: Annotated[str | None, typer.Option(help="Override the network: fruit_attention or paper.")] = None,
    no_bc: Annotated[bool, typer.Option("--no-bc", help="Pure PPO: no behaviour-cloning warm start.")] = False,
    threads: Annotated[int, typer.Option(help="Torch threads.")] = 1,
    max_wall_s: Annotated[float | None, typer.Option(help="Stop PPO after this many seconds (resume later).")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar (off for runs logged to a file).")] = True,
    json_out: JsonOption = False,
) -> None:
    """Train a policy; Ctrl-C or --max-wall-s stops it with a checkpoint you can --resume."""
    from harvestplan.util.extras import require_extra

    require_extra("rl", "harvestplan train")
    from harvestplan.learning.config import load_config
    from harvestplan.learning.config import preset as make_preset
    from harvestplan.learning.train import train as run
    from harvestplan.util.validate import check_float, check_int, check_output_dir

    check_output_dir(out)
    check_int(threads, "--threads", 1, 256)
    if max_wall_s is not None:
        check_float(max_wall_s, "--max-wall-s", 0.0, 1e7, lo_open=True)
    last = out / "checkpoints" / "last"
    if resume and not (last.with_suffix(".json").is_file() and last.with_suffix(".safetensors").is_file()):
        from harvestplan.errors import PolicyFileError

        raise PolicyFileError(f"--resume: no resumable state in {out} (need {last}.json and {last}.safetensors); "
                              "check --out, or start a new run without --resume")
    if out.exists() and any(out.iterdir()) and not resume and (out / "checkpoints").exists():
        from harvestplan.cli.common import OutputExistsError

        raise OutputExistsError(f"{out} already holds a training run; pass --resume to continue it or choose another --out")
    if not progress:  # a run logged to a file: its progress as log lines (rounds, chunks, evaluations)
        import logging

        logging.getLogger("harvestplan.learning").setLevel(logging.INFO)
    cfg = load_config(config) if config else make_preset(preset)
    if network:
        cfg = cfg.with_(network=network)
    if no_bc:
        cfg = cfg.with_(bc=replace(cfg.bc, teacher=""))
    if init_policy is not None:
        cfg = cfg.with_(init_policy=init_policy)
    res = run(cfg, out, resume=resume, threads=threads, max_wall_s=max_wall_s, progress=progress)
    if json_out:
        emit_json("train-result", {"steps": res.steps, "last_score": res.last_score, "best_score": res.best_score,
                                   "files": files_record({"best_policy": res.best, "run": out})})
        return
    out_console.print(f"done: {res.steps} steps; last eval score {res.last_score:.1f}, best {res.best_score:.1f}")
    out_console.print(f"best policy: {res.best}")


def register(app: typer.Typer) -> None:
    """Add the command to the app."""
    app.command()(train)
