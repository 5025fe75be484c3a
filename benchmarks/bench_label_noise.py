"""How much a rollout label depends on its completion (issue 11, session 7).

    python benchmarks/bench_label_noise.py [--episodes 48] [--seed 77] [--policy PATH]

The shipped (or given) policy drives scenes of the training families (20-60 fruits, the paper's
robot); at about 8 states per episode its top-3 decisions and greedy's choice are each committed
and completed twice, by the student's greedy decoding and by the greedy rule (the one
simulator times both, :func:`harvestplan.learning.expert.completion_values`). Printed: how often
the two completions give the same label (the rule of ``[expert]`` with ``tie_s = 0.25``), the
correlation of the candidates' makespan differences to the student's own choice under the two
completions, and how often those differences have the same sign where both exceed 0.25 s. A
label that a feature of the state decides would agree under any reasonable completion.
Deterministic (seeded scenes and states); CPU time printed.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Iterator

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from harvestplan.learning.expert import completion_values  # noqa: E402
from harvestplan.learning.policy_files import load_policy  # noqa: E402
from harvestplan.learning.policy_planner import PolicyRunner  # noqa: E402
from harvestplan.learning.presets import TRAIN_FAMILIES  # noqa: E402
from harvestplan.planners.greedy import GreedyPlanner  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402
from harvestplan.sim.simulator import Simulator  # noqa: E402

TIE_S = 0.25


def _label(order: list[int], vals: np.ndarray) -> int:
    return order[int(np.argmin(vals))] if vals.min() < vals[0] - TIE_S else order[0]


def runner_for(policy: str | None) -> PolicyRunner:
    """The policy (default: the shipped one) on the paper's robot, one thread, every fruit a token."""
    th.set_num_threads(1)
    module, meta = load_policy(policy)
    return PolicyRunner(module, meta, paper_robot(), max_tokens=int(meta["layout"]["n_max"]))


def training_scenes(runner: PolicyRunner, rng: np.random.Generator, episodes: int) -> Iterator[Scene]:
    """One seeded scene per episode, 20-60 fruits, cycling through the training families."""
    for ep in range(episodes):
        yield make_scene(runner.robot, int(rng.integers(20, 61)), rng, TRAIN_FAMILIES[ep % len(TRAIN_FAMILIES)])


def labelled_states(runner: PolicyRunner, scene: Scene, rng: np.random.Generator) -> Iterator[tuple]:
    """Drive one episode with the student; at about 8 sampled states yield ``(sim, public, order, cands)``.

    ``order`` is the student's top 3 and greedy's choice (flat actions), ``cands`` the same as (fruit, arm).
    """
    sim, pub, M = Simulator(runner.robot, scene, record_trace=False), scene.public(), runner.M
    greedy = GreedyPlanner()
    while not sim.done:
        lg = runner.logits([sim], pub.observed_m)[0]
        if rng.random() < 8 / scene.num_fruits:
            order = [int(a) for a in np.argsort(-lg, kind="stable")[:3] if np.isfinite(lg[a])]
            gf, ga = greedy.decide(sim, pub, rng)
            g = int(gf) * M + int(ga)
            if g not in order and np.isfinite(lg[g]):
                order.append(g)
            if len(order) > 1:
                yield sim, pub, order, [divmod(a, M) for a in order]
        sim.decide(*divmod(int(np.argmax(lg)), M))


def episode(runner: PolicyRunner, scene: Scene, rng: np.random.Generator, out: dict[str, list]) -> None:
    """At the labelled states of one episode record both completions' values."""
    for sim, pub, order, cands in labelled_states(runner, scene, rng):
        vs = completion_values(runner, sim, pub, cands, "student")
        vg = completion_values(runner, sim, pub, cands, "greedy")
        out["agree"].append(_label(order, vs) == _label(order, vg))
        out["d_student"] += list(vs[1:] - vs[0])
        out["d_greedy"] += list(vg[1:] - vg[0])


def main() -> None:
    """Print the agreement figures of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=48)
    ap.add_argument("--seed", type=int, default=77)
    ap.add_argument("--policy", default=None, help="policy file (default: the shipped policy)")
    a = ap.parse_args()
    runner = runner_for(a.policy)
    rng = np.random.default_rng(a.seed)
    out: dict[str, list] = {"agree": [], "d_student": [], "d_greedy": []}
    c0 = time.process_time()
    for scene in training_scenes(runner, rng, a.episodes):
        episode(runner, scene, rng, out)
    ds, dg = np.array(out["d_student"]), np.array(out["d_greedy"])
    both = (np.abs(ds) > TIE_S) & (np.abs(dg) > TIE_S)
    print(f"labelled states {len(out['agree'])}; same label under both completions {np.mean(out['agree']):.3f}; "
          f"correlation of candidate - own-choice makespans {np.corrcoef(ds, dg)[0, 1]:.3f}; "
          f"same sign where both differences exceed {TIE_S} s {np.mean(np.sign(ds[both]) == np.sign(dg[both])):.3f} "
          f"({both.sum()} pairs); {time.process_time() - c0:.1f} CPU-s")


if __name__ == "__main__":
    main()
