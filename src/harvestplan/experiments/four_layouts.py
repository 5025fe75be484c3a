"""Four layouts against varied layouts (the paper's claim, Sec. 4.1.2), with the paper's method's recipe.

    python -m harvestplan.experiments.four_layouts /work/runs/paper-method /work/runs/four-layouts \\
        docs/results --steps 100000

Both arms start from the same checkpoint of the paper's-method run (the curriculum's first
stage, one fixed 50-fruit layout) and continue with the same PPO settings for ``--steps``
env steps: one on four fixed layouts (20, 30, 40 and 50 fruits, drawn once), the other on a
new random layout of 20-50 fruits at every reset (the paper's final stage). Each is then
evaluated (greedy decoding) on held-out layouts it never saw (seeds 2,000,000 + i, 10 of
25 and 10 of 50 fruits, static, and the same layouts with the paper's failures) and the
result is written to ``four_layouts.json`` for the report. Resumable: a finished arm is
skipped, an interrupted one continues from its checkpoint.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.learning.config import StageConfig, load_config, preset
from harvestplan.util.files import atomic_write_text

EVAL_SEED = 2_000_000
EVAL_LAYOUTS = 10  # per size (25 and 50 fruits)
ARMS = {"four fixed layouts": "layouts", "varied random layouts": "random"}


def _config(start_step: int, mode: str, steps: int, existing: Path | None = None):  # noqa: ANN202 - TrainConfig
    """The arm's config: the preset's PPO settings, or those the arm was started with (a resumed arm keeps them)."""
    base = load_config(existing) if existing is not None and existing.is_file() else preset("paper-method")
    stages = (StageConfig("pretrained", "fixed", start_step, 50, 50),
              StageConfig("four-layouts" if mode == "layouts" else "random", mode, steps, 20, 50))
    return base.with_(stages=stages, vec_env="dummy", eval_every_steps=20_000, checkpoint_every_steps=20_000,
                      snapshot_every_steps=0, eval_scenes=8)


def run_arm(src_run: Path, out: Path, mode: str, steps: int, start: Path | None,
            max_wall_s: float | None = None) -> Path:
    """Train one arm from the source run's checkpoint (copied once, so both arms share it)."""
    from harvestplan.learning.policy_io import load_policy_file
    from harvestplan.learning.train import train

    ck = out / "checkpoints"
    if not (ck / "last.json").exists():
        ck.mkdir(parents=True, exist_ok=True)
        for suf in (".json", ".safetensors"):
            shutil.copyfile((start or src_run / "checkpoints" / "last").with_suffix(suf), ck / f"last{suf}")
    step0 = load_policy_file(start or src_run / "checkpoints" / "last").step
    cfg = _config(step0, mode, steps, out / "config.toml")
    if load_policy_file(ck / "last").step < cfg.total_steps:
        train(cfg, out, resume=True, progress=False, max_wall_s=max_wall_s)
    return ck / "last"


def evaluate_arm(stem: Path) -> dict[str, Any]:
    """Greedy decoding of a checkpoint on the held-out layouts (static and with the paper's failures).

    Returns the means and, under ``per_scene``, each layout's makespan (same order for every
    arm, so arms compare layout by layout).
    """
    from harvestplan.learning.curriculum import held_out_scenes
    from harvestplan.learning.game_obs import run_episode
    from harvestplan.learning.policy_files import module_from_file
    from harvestplan.learning.policy_io import load_policy_file
    from harvestplan.robot.io import paper_robot

    robot = paper_robot()
    pf = load_policy_file(stem, robot=robot)
    module = module_from_file(pf, str(stem))
    n_max = int(pf.meta["n_max"])
    res = {tag: [run_episode(module, robot, sc, n_max) for n in (25, 50)
                 for sc in held_out_scenes(robot, n, EVAL_LAYOUTS, first_seed=EVAL_SEED, dynamic=dyn)]
           for tag, dyn in (("static", False), ("dynamic", True))}
    return {"steps": pf.step, "static_makespan_s": float(np.mean([r["makespan_s"] for r in res["static"]])),
            "dynamic_makespan_s": float(np.mean([r["makespan_s"] for r in res["dynamic"]])),
            "dynamic_remaining": float(np.mean([r["remaining"] for r in res["dynamic"]])),
            "per_scene": {tag: [float(r["makespan_s"]) for r in rs] for tag, rs in res.items()}}


def paired(a: list[float], b: list[float]) -> dict[str, float]:
    """Mean of ``a - b`` layout by layout, its standard error, and how many layouts ``a`` wins."""
    d = np.asarray(a) - np.asarray(b)
    return {"mean_s": float(d.mean()), "se_s": float(d.std(ddof=1) / np.sqrt(len(d))), "a_better": int((d < 0).sum()),
            "layouts": len(d)}


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src_run")
    ap.add_argument("out")
    ap.add_argument("report_dir")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--max-wall-s", type=float, default=None, help="stop each arm's training after this long (resumable)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    start = out / "start"
    if not start.with_suffix(".json").exists():  # one shared starting checkpoint for both arms
        out.mkdir(parents=True, exist_ok=True)
        for suf in (".json", ".safetensors"):
            shutil.copyfile((Path(a.src_run) / "checkpoints" / "last").with_suffix(suf), start.with_suffix(suf))
    runs = {}
    for label, mode in ARMS.items():
        stem = run_arm(Path(a.src_run), out / mode, mode, a.steps, start, a.max_wall_s)
        runs[label] = evaluate_arm(stem)
    start_eval = evaluate_arm(start)
    runs = {"shared start (stage 1 only)": start_eval, **runs}
    rep = Path(a.report_dir)
    rep.mkdir(parents=True, exist_ok=True)
    doc = {"note": _note(runs, checkpoint_jitter(out)), "runs": runs}
    atomic_write_text(rep / "four_layouts.json", json.dumps(doc, indent=1) + "\n")
    print(json.dumps({k: {m: v for m, v in r.items() if m != "per_scene"} for k, r in runs.items()}, indent=1))


def checkpoint_jitter(out: Path) -> float | None:
    """Largest change of an arm's in-run held-out makespan between neighbouring checkpoints (its noise floor)."""
    import csv

    steps = []
    for mode in ARMS.values():
        p = out / mode / "eval.csv"
        if p.is_file():
            with p.open(newline="") as fh:
                m = [float(r["eval_static_makespan_s"]) for r in csv.DictReader(fh)]
            steps += [abs(b - a) for a, b in zip(m, m[1:])]
    return max(steps) if steps else None


def _note(runs: dict[str, dict[str, Any]], jitter: float | None) -> str:
    """The report's paragraph: set-up, budgets, the paired comparison, and what it can and cannot say."""
    four, varied, start = runs["four fixed layouts"], runs["varied random layouts"], runs["shared start (stage 1 only)"]
    st, dy = (paired(four["per_scene"][t], varied["per_scene"][t]) for t in ("static", "dynamic"))
    better = "four fixed layouts" if st["mean_s"] < 0 else "varied layouts"
    return (
        f"Both arms continue the paper's-method run from its checkpoint at step {start['steps']:,} (stage 1, one fixed "
        "50-fruit layout) with the same PPO settings (Table 1, 2 env copies x 1024 steps per rollout): one on four "
        "fixed layouts (20, 30, 40, 50 fruits, drawn once), one on a new random 20-50 fruit layout at every reset "
        f"(the paper's final stage). Steps trained from the shared start: {four['steps'] - start['steps']:,} "
        f"(four layouts) and {varied['steps'] - start['steps']:,} (varied); the paper trains 1e8. Held-out: "
        f"{EVAL_LAYOUTS} + {EVAL_LAYOUTS} layouts of 25 and 50 fruits that neither arm nor the main run ever saw "
        f"(seeds {EVAL_SEED:,} + i), greedy decoding; dynamic = the same layouts with the paper's failures (p = 0.2). "
        f"Layout by layout, four layouts minus varied: static {st['mean_s']:+.1f} s (standard error {st['se_s']:.1f} s; "
        f"four layouts shorter on {st['a_better']} of {st['layouts']}), dynamic {dy['mean_s']:+.1f} s (SE "
        f"{dy['se_s']:.1f} s). The paper's claim is that varied layouts generalise better; at this budget "
        f"{better} come out ahead (the shared start: {start['static_makespan_s']:.1f} s static, four layouts "
        f"{four['static_makespan_s']:.1f} s, varied {varied['static_makespan_s']:.1f} s). Caveat: "
        f"{100.0 * (four['steps'] - start['steps']) / 1e8:.2f} % of the paper's budget per arm, and "
        + (f"the arms' own 8 + 8-layout evaluations move by up to {jitter:.1f} s between neighbouring checkpoints, "
           if jitter is not None else "")
        + "so it measures the set-up, not the claim.")


if __name__ == "__main__":
    main()
