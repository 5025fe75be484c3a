"""Training speed of the paper's method (issue 12): env steps/s alone, and PPO steps/s end to end.

    python benchmarks/bench_paper_method.py --steps 8192

1. The game env with the curriculum's first stage, random valid actions, one process: the
   ceiling the simulator and the observation set.
2. ``train()`` with the ``paper-method`` preset for ``--steps`` env steps (no evaluations, no
   checkpoints), for each vec-env layout given: SB3's rollouts, PPO updates and IPC included.
Prints steps/s and the ratio of each layout to the first.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from dataclasses import replace

import numpy as np


def env_steps_per_s(steps: int) -> float:
    """Random valid actions in one LearningEnv (game observation), steps/s."""
    from harvestplan.learning.config import preset
    from harvestplan.learning.curriculum import LearningEnv
    from harvestplan.robot.io import paper_robot

    cfg = preset("paper-method")
    env = LearningEnv(paper_robot(), 50, cfg.stages[0], seed=0, layout_seed=0, reward_scale=0.05, observation="game")
    env.reset()
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.choice(np.flatnonzero(env.action_masks()))))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def ppo_steps_per_s(vec_env: str, n_envs: int, steps: int) -> float:
    """End-to-end PPO training of the paper-method preset, steps/s."""
    from harvestplan.learning.config import preset
    from harvestplan.learning.train import train

    cfg = preset("paper-method")
    cfg = cfg.with_(vec_env=vec_env, eval_every_steps=10**12, checkpoint_every_steps=10**12, snapshot_every_steps=0,
                    ppo=replace(cfg.ppo, n_envs=n_envs, n_steps=2048 // n_envs),
                    stages=(replace(cfg.stages[0], steps=steps),))
    out = tempfile.mkdtemp(prefix="bench_pm_")
    try:
        t0 = time.perf_counter()
        res = train(cfg, out, progress=False)
        return res.steps / (time.perf_counter() - t0)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    """Print the figures (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8192)
    ap.add_argument("--layouts", default="subproc:2,dummy:2,dummy:8", help="vec_env:n_envs, comma-separated")
    a = ap.parse_args()
    print(f"env alone (game observation, random actions, 1 process): {env_steps_per_s(a.steps):.0f} steps/s")
    first = None
    for item in a.layouts.split(","):
        ve, n = item.split(":")
        sps = ppo_steps_per_s(ve, int(n), a.steps)
        first = first or sps
        print(f"PPO paper-method, {ve} x {n}: {sps:.0f} steps/s ({sps / first:.2f}x the first)")


if __name__ == "__main__":
    main()
