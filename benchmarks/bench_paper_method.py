"""Training speed of the paper's method (issue 12): env steps/s alone, and PPO steps/s end to end.

    python benchmarks/bench_paper_method.py --steps 8192
    python benchmarks/bench_paper_method.py --layouts subproc:2:v,dummy:16 --repeat 2
    python benchmarks/bench_paper_method.py --breakdown 16     # where a step's CPU time goes

1. The game env with the curriculum's first stage, random valid actions, one process: the
   ceiling the simulator and the observation set.
2. ``train()`` with the ``paper-method`` preset for ``--steps`` env steps (no evaluations, no
   checkpoints), for each vec-env layout ``vec_env:n_envs[:v]`` given (rollout kept at 2048
   transitions: ``n_steps = 2048 / n_envs``; ``:v`` keeps torch's distribution argument
   checks on, the code before issue 12's speed-up). Each runs in a child process, so its CPU
   time counts the env subprocesses too (warm-up excluded): on a shared machine steps per
   CPU second compare, steps per wall second do not.
Prints steps/s (CPU and wall) and the CPU ratio of each layout to the first.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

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


def _tree_cpu_s(pids: list[int]) -> float:
    """User + system CPU seconds of these processes so far (``/proc/PID/stat``; Linux)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


def ppo_steps_per_s(vec_env: str, n_envs: int, steps: int, validate: bool = False) -> tuple[float, float]:
    """PPO of the paper-method preset (``train``'s model and torch settings): (steps per CPU s, per wall s).

    A warm-up rollout and update run first; the CPU time counts this process and every env
    subprocess, start-up excluded.
    """
    import torch as th

    from harvestplan.learning.config import preset
    from harvestplan.learning.train import make_model
    from harvestplan.robot.io import load_robot

    th.set_num_threads(1)  # as train() sets them
    th.distributions.Distribution.set_default_validate_args(validate)
    cfg = preset("paper-method")
    cfg = cfg.with_(vec_env=vec_env, ppo=replace(cfg.ppo, n_envs=n_envs, n_steps=2048 // n_envs))
    model = make_model(cfg, load_robot(cfg.robot), 0, 0, None)
    model.learn(2048)
    pids = [os.getpid(), *(p.pid for p in getattr(model.env, "processes", []))]
    c0, t0 = _tree_cpu_s(pids), time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    cpu_s, wall_s = _tree_cpu_s(pids) - c0, time.perf_counter() - t0
    model.env.close()
    return steps / cpu_s, steps / wall_s


def breakdown(n_envs: int, steps: int) -> dict[str, float]:
    """CPU ms per env step of the in-process layout: env steps, masks, policy forward (+buffer, callback), update."""
    import torch as th

    from harvestplan.learning.config import preset
    from harvestplan.learning.train import make_model
    from harvestplan.robot.io import load_robot

    th.set_num_threads(1)
    th.distributions.Distribution.set_default_validate_args(False)
    cfg = preset("paper-method")
    cfg = cfg.with_(vec_env="dummy", ppo=replace(cfg.ppo, n_envs=n_envs, n_steps=2048 // n_envs))
    model = make_model(cfg, load_robot(cfg.robot), 0, 0, None)
    acc: dict[str, float] = {}

    def timed(obj: object, name: str, key: str) -> None:
        inner = getattr(obj, name)

        def wrapper(*args: object, **kwargs: object) -> object:
            c = time.process_time()
            try:
                return inner(*args, **kwargs)
            finally:
                acc[key] = acc.get(key, 0.0) + time.process_time() - c

        setattr(obj, name, wrapper)

    for obj, name, key in ((model, "collect_rollouts", "rollout"), (model, "train", "update"),
                           (model.env, "step_wait", "env step"), (model.env, "env_method", "action masks")):
        timed(obj, name, key)
    model.learn(2048)
    acc.clear()
    c0 = time.process_time()
    model.learn(steps, reset_num_timesteps=False)
    total = time.process_time() - c0
    acc["policy forward, buffer, callback"] = acc["rollout"] - acc["env step"] - acc["action masks"]
    return {"total": 1e3 * total / steps, **{k: 1e3 * v / steps for k, v in acc.items() if k != "rollout"}}


def measure_child(spec: str, steps: int) -> tuple[float, float]:
    """Run one layout in a fresh child process; (steps per CPU second, steps per wall second)."""
    out = subprocess.run([sys.executable, __file__, "--one", spec, "--steps", str(steps)], check=True,
                         capture_output=True, text=True).stdout
    info = json.loads(out.strip().splitlines()[-1])
    return info["cpu"], info["wall"]


def main() -> None:
    """Print the figures (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8192)
    ap.add_argument("--layouts", default="subproc:2:v,dummy:8,dummy:16,dummy:32",
                    help="vec_env:n_envs[:v], comma-separated (:v = distribution checks on, the old code path)")
    ap.add_argument("--repeat", type=int, default=1, help="measure the layouts this many times, interleaved")
    ap.add_argument("--breakdown", type=int, metavar="N_ENVS", help="only the CPU split per step of dummy x N_ENVS")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.breakdown:
        b = breakdown(a.breakdown, a.steps)
        print(f"dummy x {a.breakdown}, CPU ms per env step: " + ", ".join(f"{k} {v:.3f}" for k, v in b.items())
              + f" ({1e3 / b['total']:.0f} steps per CPU s)")
        return
    if a.one:
        ve, n, *flag = a.one.split(":")
        cpu, wall = ppo_steps_per_s(ve, int(n), a.steps, validate=flag == ["v"])
        print(json.dumps({"cpu": cpu, "wall": wall}))
        return
    print(f"env alone (game observation, random actions, 1 process): {env_steps_per_s(a.steps):.0f} steps/s wall")
    specs = a.layouts.split(",")
    cpu: dict[str, list[float]] = {s: [] for s in specs}
    for r in range(a.repeat):
        for spec in specs:
            c, w = measure_child(spec, a.steps)
            cpu[spec].append(c)
            print(f"[{r + 1}] PPO paper-method, {spec}: {c:.0f} steps per CPU s (whole process tree), {w:.0f} steps per wall s", flush=True)
    first = sum(cpu[specs[0]]) / len(cpu[specs[0]])
    for spec in specs:
        mean = sum(cpu[spec]) / len(cpu[spec])
        print(f"mean {spec}: {mean:.0f} steps per CPU s ({mean / first:.2f}x the first)")


if __name__ == "__main__":
    main()
