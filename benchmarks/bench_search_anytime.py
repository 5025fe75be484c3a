"""Where ppo-search's budget goes, and what it and ``best`` return as their work grows (issue 11, session 9).

    python benchmarks/bench_search_anytime.py profile --sizes 25,50 --scenes 1
    python benchmarks/bench_search_anytime.py curve --sizes 25,50 --scenes 2 --fractions 0.25,0.5,1,2,4

``profile``: per size, the CPU seconds (``time.process_time``) of ppo-search's phases on each
scene: the greedy and mirrored policy rollouts, one sampled batch of 8, and the local search's
moves per CPU second; and of ``best``'s: its greedy-portfolio start, its two GA starts, and its
LNS iterations per CPU second.

``curve``: the anytime curve of both planners at work stops (so the makespans are the same on any
machine): for each fraction F of their calibrated budgets, ``best`` at F x its 4 CPU-s iterations
(``bench_quality.BEST_ITERS_PER_CPU_S`` x 4 F) and ``ppo-search`` at F x its 1 CPU-s evaluations
(``bench_quality.PPO_SEARCH_WORK_1S``, the benchmark's configuration); printed: mean makespan and CPU
per plan. ``--spec`` adds ppo-search variants (a JSON object ``label: options``, merged over the
benchmark's configuration, ``max_evaluations`` scaled by F).

Scenes: seeded **validation** scenes of the training families (``seeds.validation_rng``, the scenes
expert iteration validates on), never the held-out benchmark's (``--heldout`` for those: the
issue's measurement, not for tuning). Paper robot, static, seed 0 (``--seeds`` for more).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from bench_quality import BEST_ITERS_PER_CPU_S, HELD_OUT, PPO_SEARCH_WORK_1S, per_cpu_s, scenes_for  # noqa: E402

from harvestplan import seeds  # noqa: E402
from harvestplan.learning.presets import TRAIN_FAMILIES  # noqa: E402
from harvestplan.learning.search_planner import PPOSearchPlanner  # noqa: E402
from harvestplan.planners.best import BEST_LOOKAHEADS  # noqa: E402
from harvestplan.planners.greedy import greedy_portfolio  # noqa: E402
from harvestplan.planners.lns import improve  # noqa: E402
from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.planners.sim_ga import SimGAPlanner  # noqa: E402
from harvestplan.planners.state import PlanningState  # noqa: E402
from harvestplan.planners.stop import MaxIterations  # noqa: E402
from harvestplan.planners.tao_ga import TaoGAPlanner  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402


def scene_set(robot: Robot, n: int, per_family: int, heldout: bool) -> list[Scene]:
    """Validation scenes of the training families (or, with ``heldout``, the benchmark's scenes)."""
    if heldout:
        return [sc for fam in HELD_OUT for sc in scenes_for(robot, fam, n, per_family, False)]
    return [make_scene(robot, n, seeds.validation_rng(i, n), fam) for fam in TRAIN_FAMILIES for i in range(per_family)]


def cpu(fn: Callable[[], object]) -> tuple[object, float]:
    """``fn()`` and the CPU seconds it took."""
    c0 = time.process_time()
    out = fn()
    return out, time.process_time() - c0


def profile_scene(robot: Robot, sc: Scene, n: int) -> dict[str, float]:
    """CPU seconds of each phase of ppo-search and of best on one scene."""
    state = PlanningState.from_scene(robot, sc)
    rng = np.random.default_rng(0)
    p = PPOSearchPlanner(**PPO_SEARCH_WORK_1S[n])
    runner = p._runner_for(robot)
    p.sample_batches = 0
    _, t_greedy = cpu(lambda: p._sample(runner, state, rng, time.perf_counter(), 1.0, True))
    p.sample_batches = 1
    _, t_one = cpu(lambda: p._sample(runner, state, rng, time.perf_counter(), 1.0, True))
    q = greedy_portfolio(state, (0,))[:3]
    _, t_lns = cpu(lambda: improve(state, *q, rng, MaxIterations(50), p.lns_params))
    _, t_port = cpu(lambda: greedy_portfolio(state, BEST_LOOKAHEADS))
    ga = [cpu(lambda g=g: g.plan_state(state, rng, MaxIterations(100)))[1]
          for g in (TaoGAPlanner(iterations=100), SimGAPlanner(iterations=100))]
    return {"greedy+mirrored rollouts": t_greedy, "one sampled batch of 8": t_one - t_greedy,
            "LNS moves per CPU-s": 5000 / t_lns, "best: greedy portfolio": t_port,
            "best: tao-ga 100 gens": ga[0], "best: sim-ga 100 gens": ga[1]}


def run_profile(args: argparse.Namespace, robot: Robot) -> None:
    """Print the mean CPU of each phase per size."""
    for n in args.sizes:
        rows = [profile_scene(robot, sc, n) for sc in scene_set(robot, n, args.scenes, args.heldout)]
        means = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
        print(f"n={n:3d} " + "  ".join(f"{k}: {v:.3f}" if v < 100 else f"{k}: {v:.0f}" for k, v in means.items()),
              flush=True)


def run_curve(args: argparse.Namespace, robot: Robot) -> None:
    """Print mean makespan and CPU per plan of best and the ppo-search variants at each work fraction."""
    variants = {"ppo-search": {}, **json.loads(args.spec)}
    for n in args.sizes:
        scenes = scene_set(robot, n, args.scenes, args.heldout)
        work = PPO_SEARCH_WORK_1S[n]
        for frac in args.fractions:
            entries: dict[str, tuple[object, int | None]] = {
                label: (get_planner("ppo-search", **{**work, **opts,
                                                     "max_evaluations": max(1, round(frac * {**work, **opts}["max_evaluations"]))}),
                        None) for label, opts in variants.items()}
            if not args.no_best:
                entries["best"] = (get_planner("best"), max(1, round(4 * frac * per_cpu_s(BEST_ITERS_PER_CPU_S, n))))
            for label, (planner, iters) in entries.items():
                spans, cpus = [], []
                for seed in range(args.seeds):
                    for sc in scenes:
                        r, c = cpu(lambda: planner.solve(robot, sc, seed=seed,
                                                         stop=None if iters is None else MaxIterations(iters)))
                        spans.append(r.result.makespan_s)
                        cpus.append(c)
                print(f"n={n:3d} F={frac:5.2f} {label:24s} mean {np.mean(spans):8.2f}  cpu {np.mean(cpus):5.2f} s  "
                      f"{[round(x, 1) for x in spans]}", flush=True)


def main() -> None:
    """Parse the arguments and run the experiment."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("experiment", choices=("profile", "curve"))
    ap.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",")], default=[25, 50])
    ap.add_argument("--scenes", type=int, default=1, help="scenes per family")
    ap.add_argument("--seeds", type=int, default=1, help="planner seeds 0..K-1 per scene")
    ap.add_argument("--fractions", type=lambda s: [float(x) for x in s.split(",")], default=[1.0])
    ap.add_argument("--spec", default="{}", help="ppo-search variants: JSON label -> options")
    ap.add_argument("--no-best", action="store_true", help="curve: leave best out")
    ap.add_argument("--heldout", action="store_true", help="the benchmark's held-out scenes (measure, do not tune)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    robot = paper_robot()
    for name in ("ppo-search", "best"):  # load and compile first
        get_planner(name).solve(robot, make_scene(robot, 10, np.random.default_rng(0)), seed=0, stop=MaxIterations(2))
    (run_profile if args.experiment == "profile" else run_curve)(args, robot)


if __name__ == "__main__":
    main()
