"""How the refit student improves with more rollout labels: a scaling curve (issue 11, session 11).

    python benchmarks/bench_label_scaling.py RUN [RUN ...] --fractions 0.125,0.25,0.5,1 --val-sizes 100,200

``RUN`` is an expert-iteration run folder: its first round's chunks, ``expert/r01/part*.npz``
(labelled states with their candidates and rollout makespans, for example recorded by ``harvestplan
train --config docs/configs/labels_mean_100_200.toml``), ``checkpoints/expert_r00`` (the weights that
recorded them) and ``timing.csv`` (the CPU of each chunk). Several runs of the same starting weights are
pooled, their chunks taken in turn.

Whole chunks (6 episodes each) are held out: every ``--holdout-every``-th chunk, alternately to a
*stop* set (the refit keeps the epoch of lowest loss on it) and a *score* set (reported: accuracy,
argmax = the shortest candidate, and regret, the rollout makespan of the argmax's candidate over the
shortest, with its standard error), so no episode gives states to both sides. The refit (the
``[expert]`` settings of ``--refit``, JSON; at least ``--min-steps`` gradient steps) starts from the
recording weights on the first 1/8, 1/4, ... of the other chunks (nested prefixes; ``--seeds``
refits per point). Each point is also validated: mean ``ppo / greedy`` makespan on ``--val-scenes``
seeded scenes of each training family at ``--val-sizes`` (``seeds.validation_rng``: the scenes
expert iteration validates on, never the benchmark's held-out families or seeds). The CPU of a
point is its labels' (their chunks' rows of ``timing.csv``; the first chunk of a run, which holds
the run's start-up, at the median chunk's cost) plus its refit's. Makespans and refits are
deterministic; the CPU times depend on the machine's load. ``--out`` writes every point as JSON.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from harvestplan import seeds  # noqa: E402
from harvestplan.learning.expert import load_chunks, validate  # noqa: E402
from harvestplan.learning.expert_config import ExpertConfig  # noqa: E402
from harvestplan.learning.expert_fit import evaluate, fit  # noqa: E402
from harvestplan.learning.policy_files import module_from_file  # noqa: E402
from harvestplan.learning.policy_io import PolicyFile, load_policy_file  # noqa: E402
from harvestplan.learning.presets import TRAIN_FAMILIES  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402

if TYPE_CHECKING:
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

Task = tuple[str, Robot, Scene]


def chunk_cpu_s(run: Path) -> dict[Path, float]:
    """CPU-s of each recorded chunk of a run (``timing.csv``'s record rows in chunk order; the first at the median)."""
    rows = []
    with open(run / "timing.csv", newline="") as fh:
        rows = [float(r["phase_cpu_s"]) for r in csv.DictReader(fh) if r["phase"].startswith("expert-record")]
    paths = sorted((run / "expert").glob("r01/part*.npz"))
    cpu = rows[: len(paths)] + [float("nan")] * (len(paths) - len(rows))
    if len(cpu) > 1:
        cpu[0] = float(np.nanmedian(cpu[1:]))
    return dict(zip(paths, cpu))


def split(runs: list[Path], every: int) -> tuple[list[Path], list[Path], list[Path]]:
    """``(train, stop, score)`` chunk paths: every ``every``-th chunk of each run held out, alternately stop / score."""
    per_run = [sorted((r / "expert").glob("r01/part*.npz")) for r in runs]
    train: list[Path] = []
    held: list[Path] = []
    for k in range(max(len(p) for p in per_run)):
        for paths in per_run:
            if k < len(paths):
                (held if k % every == every - 1 else train).append(paths[k])
    return train, held[0::2], held[1::2]


def validation_tasks(sizes: list[int], scenes: int) -> list[Task]:
    """``(key, robot, scene)``: ``scenes`` validation scenes of each training family at each size, paper robot."""
    robot = paper_robot()
    return [(f"paper/{fam}/{n}/{i}", robot, make_scene(robot, n, seeds.validation_rng(i, n), fam))
            for n in sizes for fam in TRAIN_FAMILIES for i in range(scenes)]


def score_point(policy: MaskableActorCriticPolicy, pf: PolicyFile, score: dict, ecfg: ExpertConfig,
                tasks: dict[int, list[Task]],
                greedy_s: dict[str, float]) -> dict[str, object]:
    """Score-set accuracy and regret, and validation ``ppo / greedy`` per size (mean, and per scene), of a policy."""
    ev = evaluate(policy, score, ecfg)
    out: dict[str, object] = {"accuracy": ev["accuracy"], "regret_s": ev["regret_s"], "regret_se_s": ev["regret_se_s"]}
    for n, tk in tasks.items():
        per = [validate(policy, pf.meta, [t], greedy_s) for t in tk]
        out[f"val_{n}"], out[f"val_{n}_scenes"] = float(np.mean(per)), per
    return out


def refit(pf: PolicyFile, data: dict, stop: dict, kw: dict, min_steps: int,
          seed: int) -> tuple[MaskableActorCriticPolicy, dict]:
    """The recording weights refit on ``data`` (early-stopped on ``stop``); the policy and the fit's statistics."""
    ecfg = ExpertConfig(**kw)
    epochs = max(ecfg.epochs, math.ceil(min_steps / max(1, math.ceil(len(data["labels"]) / ecfg.batch_size))))
    ecfg = ExpertConfig(**{**kw, "epochs": epochs})
    policy = module_from_file(pf, "student")
    ref = module_from_file(pf, "reference") if ecfg.kl_coef > 0 else None
    stats = fit(policy, data, ecfg, seed=seed, reference=ref, holdout=stop)
    return policy, {**stats, "epochs": epochs}


def main() -> None:
    """Print (and with ``--out`` save) one line per point of the curve; the first is the recording policy."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--fractions", default="0.125,0.25,0.5,1")
    ap.add_argument("--holdout-every", type=int, default=4)
    ap.add_argument("--refit", default='{"epochs": 10, "learning_rate": 1e-4, "kl_coef": 1.0}')
    ap.add_argument("--min-steps", type=int, default=200, help="gradient steps at least (small subsets: more epochs)")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--val-sizes", default="100,200")
    ap.add_argument("--val-scenes", type=int, default=4)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    th.set_num_threads(1)
    kw = json.loads(a.refit)
    pf = load_policy_file(a.runs[0] / "checkpoints" / "expert_r00")
    cpu = {p: c for r in a.runs for p, c in chunk_cpu_s(r).items()}
    train, stop_p, score_p = split(a.runs, a.holdout_every)
    stop, score = load_chunks(stop_p), load_chunks(score_p)
    tasks = {n: validation_tasks([n], a.val_scenes) for n in (int(s) for s in a.val_sizes.split(","))}
    greedy_s: dict[str, float] = {}
    ecfg = ExpertConfig(**kw)
    print(f"{len(train)} training chunks, {len(stop['labels'])} stop and {len(score['labels'])} score states "
          f"({len(stop_p)} / {len(score_p)} chunks); refit {kw}", flush=True)
    points = [{"fraction": 0.0, "chunks": 0, "states": 0, "label_cpu_s": 0.0, "refit_cpu_s": 0.0, "seed": None,
               **score_point(module_from_file(pf, "start"), pf, score, ecfg, tasks, greedy_s)}]
    print(json.dumps({k: v for k, v in points[-1].items() if not k.endswith("_scenes")}), flush=True)
    for frac in (float(f) for f in a.fractions.split(",")):
        chunks = train[: max(1, round(frac * len(train)))]
        data = load_chunks(chunks)
        for s in range(a.seeds):
            c0 = time.process_time()
            policy, stats = refit(pf, data, stop, kw, a.min_steps, seed=11 + s)
            points.append({"fraction": frac, "chunks": len(chunks), "states": int(len(data["labels"])),
                           "label_cpu_s": float(sum(cpu[c] for c in chunks)), "refit_cpu_s": time.process_time() - c0,
                           "seed": s, "epoch": stats["epoch"], "epochs": stats["epochs"],
                           "train_accuracy": stats["accuracy"],
                           **score_point(policy, pf, score, ecfg, tasks, greedy_s)})
            print(json.dumps({k: v for k, v in points[-1].items() if not k.endswith("_scenes")}), flush=True)
            if a.out:
                a.out.write_text(json.dumps(points, indent=1))
    if a.out:
        a.out.write_text(json.dumps(points, indent=1))


if __name__ == "__main__":
    main()
