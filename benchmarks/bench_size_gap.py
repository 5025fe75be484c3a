"""Why the learned policy's edge over greedy shrinks with the scene's size (issue 11, session 8).

    python benchmarks/bench_size_gap.py tokens  --sizes 100,200 --scenes 3 --spec 50,20,30,40,75,100,0
    python benchmarks/bench_size_gap.py globals --sizes 100,200 --scenes 2 --spec base,r,rf,t,rt,rft,c,rfz
    python benchmarks/bench_size_gap.py hybrid  --sizes 100,200 --scenes 3 --spec tail:25,tail:50,head:25,head:50
    python benchmarks/bench_size_gap.py gate    --sizes 100,200 --scenes 3 --spec margin:0.25,rank:2,prob:0.3
    python benchmarks/bench_size_gap.py teacher --sizes 25,50,100 --scenes 2 --spec 1.0
    python benchmarks/bench_size_gap.py labels  --sizes 25,50,100 --scenes 1 --spec student

Every variant is a single run of the one simulator on seeded **validation** scenes of the
training families (``seeds.validation_rng(i, n)``, the scenes expert iteration validates on, never
the held-out benchmark's), paper robot, static; printed: mean ``variant / greedy`` over the scenes,
its standard error, and CPU per plan. ``--spec`` lists the variants of the experiment:

- ``tokens``: ``ppo`` with ``max_tokens = K`` (0: every fruit a token; 50: the default).
- ``globals``: ``ppo`` with its three scene-level inputs (time / 300 s, remaining / n, remaining / 50)
  rewritten where the scene has more fruits than the network's tokens (``K = 50``); letters combine:
  ``r`` remaining capped at K, ``f`` the remaining fraction of a K-fruit window, ``t`` time x K / n,
  ``c`` time capped at 300 s, ``z`` time 0; ``base`` unchanged.
- ``hybrid``: the greedy rule until ``K`` fruits are left, then ``ppo`` (``tail:K``), or the reverse
  (``head:K``): where in the plan the policy gains or loses against greedy.
- ``gate``: ``ppo``, but greedy's choice where the policy is unsure: its logit within ``margin:X``
  of the top, among the policy's top ``rank:R``, or with policy probability at least ``prob:P``.
- ``teacher``: expert iteration's labelling rule as a planner (the student's top 3 and greedy's
  choice, each completed by the student, the best taken if it beats the student's own choice by
  0.25 s) on a share ``P`` of the decisions: the teacher a refit could at best imitate.
- ``labels``: not a planner: one expert-iteration episode (``expert.pilot_episode``, the
  ``cpu-pilot`` preset's labelling) per scene with ``[expert] driver = D`` (``student``: DAgger,
  the student's own trajectory; ``teacher``: each label executed); printed: the labelled states,
  the share whose label differs from the student's choice, and the share where the network's
  argmax on the stored training view (``student_view``) is the student's choice (1: the stored
  observation is what the planner saw).
Deterministic (seeded scenes, no wall-clock budget); only the CPU times depend on the load.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from harvestplan import seeds  # noqa: E402
from harvestplan.learning.bc import _forward  # noqa: E402
from harvestplan.learning.expert import candidate_actions, completion_values, pilot_episode  # noqa: E402
from harvestplan.learning.expert_config import ExpertConfig  # noqa: E402
from harvestplan.learning.features import ObservationEncoder  # noqa: E402
from harvestplan.learning.policy_files import load_policy  # noqa: E402
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner  # noqa: E402
from harvestplan.learning.presets import TRAIN_FAMILIES, preset_dict  # noqa: E402
from harvestplan.planners.base import OnlinePlanner, run_online  # noqa: E402
from harvestplan.planners.greedy import GreedyPlanner  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.io import load_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402
from harvestplan.sim.simulator import Simulator  # noqa: E402

TOKENS = 50  # the shipped policy's n_max: its token limit at planning time
TIE_S = 0.25  # the cpu-pilot preset's tie_s


def scale_globals(glob: np.ndarray, n: int, spec: str) -> np.ndarray:
    """The global vector with its last three entries rewritten as ``spec`` says (module docstring)."""
    g = glob.copy()
    if n <= TOKENS or spec == "base":
        return g
    k = g.shape[0] - 3
    t, rem = g[k] * 300.0, g[k + 2] * 50.0
    if "r" in spec:
        g[k + 2] = min(rem, TOKENS) / 50.0
    if "f" in spec:
        g[k + 1] = min(rem, TOKENS) / TOKENS
    if "t" in spec:
        g[k] = t * TOKENS / n / 300.0
    if "c" in spec:
        g[k] = min(t, 300.0) / 300.0
    if "z" in spec:
        g[k] = 0.0
    return g


class _ScaledEncoder:
    """An :class:`ObservationEncoder` whose global vector goes through :func:`scale_globals`."""

    def __init__(self, enc: ObservationEncoder, n: int, spec: str) -> None:
        self._enc, self._n, self._spec = enc, n, spec

    def encode_parts(self, sim: Simulator, observed_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        tok, glob = self._enc.encode_parts(sim, observed_m)
        return tok, scale_globals(glob, self._n, self._spec)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._enc, name)


class _ScaledRunner(PolicyRunner):
    """A runner whose encoders rewrite the scene-level inputs (:func:`scale_globals`)."""

    spec = "base"

    def encoder(self, num_fruits: int) -> Any:
        return _ScaledEncoder(super().encoder(num_fruits), num_fruits, self.spec)


def runner(robot: Robot, max_tokens: int = TOKENS, cls: type[PolicyRunner] = PolicyRunner) -> PolicyRunner:
    """The shipped policy on ``robot`` (one thread), as ``cls``."""
    th.set_num_threads(1)
    module, meta = load_policy(None)
    return cls(module, meta, robot, max_tokens=max_tokens or None)


class Hybrid(OnlinePlanner):
    """The greedy rule and ``ppo`` by the fruits left: ppo while at most ``k`` are left (``tail``) or more (``head``)."""

    name = "ppo-greedy-hybrid"

    def __init__(self, run: PolicyRunner, mode: str, k: int) -> None:
        self.ppo, self.greedy, self.mode, self.k = PPOPlanner(runner=run), GreedyPlanner(), mode, k

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator) -> None:
        self.ppo.begin(robot, public_scene, rng)
        self.left = public_scene.num_fruits  # static scenes: one fruit per decision

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        use_ppo = (self.left <= self.k) == (self.mode == "tail")
        self.left -= 1
        return (self.ppo if use_ppo else self.greedy).decide(sim, public_scene, rng)


class _Lookahead(PPOPlanner):
    """``ppo``, its decision replaced by greedy's where unsure (``gate``) or by a rollout's winner (``teacher``)."""

    def __init__(self, run: PolicyRunner, mode: str, x: float) -> None:
        super().__init__(runner=run)
        self.mode, self.x, self.greedy = mode, x, GreedyPlanner()
        self.changed, self.decisions = 0, 0

    def _greedy_action(self, sim: Simulator, pub: Scene, rng: np.random.Generator) -> int:
        f, a = self.greedy.decide(sim, pub, rng)
        return int(f) * self._runner.M + int(a)

    def _gate(self, lg: np.ndarray, top: int, g: int) -> int:
        """Greedy's choice ``g`` where the policy is unsure about its own ``top`` (module docstring)."""
        if g == top or not np.isfinite(lg[g]):
            return top
        p = np.exp(lg - lg[top])
        use = {"margin": lg[top] - lg[g] < self.x, "prob": p[g] / p.sum() >= self.x,
               "rank": g in np.argsort(-lg, kind="stable")[: int(self.x)]}[self.mode]
        return g if use else top

    def _teacher(self, sim: Simulator, pub: Scene, lg: np.ndarray, top: int, g: int) -> int:
        """Expert iteration's label: the student's top 3 and greedy's choice, completed by the student."""
        order = candidate_actions(lg, 3, g)
        vals = completion_values(self._runner, sim, pub, [divmod(a, self._runner.M) for a in order], "student")
        b = int(np.argmin(vals))
        return order[b] if vals[b] < vals[0] - TIE_S else top

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        run = self._runner
        lg = run.logits([sim], public_scene.observed_m)[0]
        top = act = int(np.argmax(lg))
        self.decisions += 1
        if self.mode != "teacher":
            act = self._gate(lg, top, self._greedy_action(sim, public_scene, rng))
        elif rng.random() < self.x:
            act = self._teacher(sim, public_scene, lg, top, self._greedy_action(sim, public_scene, rng))
        self.changed += act != top
        return divmod(act, run.M)


def planner_for(exp: str, spec: str, robot: Robot) -> OnlinePlanner:
    """The planner of one variant ``spec`` of experiment ``exp`` (module docstring)."""
    if exp == "tokens":
        return PPOPlanner(runner=runner(robot, int(spec)))
    if exp == "globals":
        run = runner(robot, cls=_ScaledRunner)
        assert isinstance(run, _ScaledRunner)
        run.spec = spec
        return PPOPlanner(runner=run)
    mode, _, x = spec.partition(":")
    if exp == "hybrid":
        return Hybrid(runner(robot), mode, int(x))
    if exp == "gate":
        return _Lookahead(runner(robot), mode, float(x))
    return _Lookahead(runner(robot), "teacher", float(spec))


def validation_scenes(robot: Robot, n: int, per_family: int) -> list[Scene]:
    """``per_family`` validation scenes of each training family (the scenes of ``expert.validation_tasks``)."""
    return [make_scene(robot, n, seeds.validation_rng(i, n), fam) for fam in TRAIN_FAMILIES for i in range(per_family)]


def measure(exp: str, specs: list[str], sizes: list[int], per_family: int,
            report: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every variant at every size; ``out["n/spec"]`` = per-scene makespans, greedy's and ppo's too."""
    robot, out = load_robot("paper"), {}
    for n in sizes:
        scenes = validation_scenes(robot, n, per_family)
        greedy = np.array([run_online(GreedyPlanner(), robot, sc, seed=0).result.makespan_s for sc in scenes])
        ppo = np.array([run_online(PPOPlanner(runner=runner(robot)), robot, sc, seed=0).result.makespan_s
                        for sc in scenes])
        out[f"{n}/greedy"], out[f"{n}/ppo"] = greedy.tolist(), ppo.tolist()
        report(f"{n} fruits, {len(scenes)} scenes: ppo / greedy {np.mean(ppo / greedy):.4f}")
        for spec in specs:
            p = planner_for(exp, spec, robot)
            c0 = time.process_time()
            ms = np.array([run_online(p, robot, sc, seed=0).result.makespan_s for sc in scenes])
            cpu = (time.process_time() - c0) / len(scenes)
            r = ms / greedy
            out[f"{n}/{spec}"] = ms.tolist()
            changed = f", changed {p.changed / max(p.decisions, 1):.3f} of decisions" if isinstance(p, _Lookahead) else ""
            report(f"{n} fruits, {exp} {spec}: / greedy {r.mean():.4f} (se {r.std() / np.sqrt(len(r)):.4f}), "
                   f"/ ppo {np.mean(ms / ppo):.4f}{changed}, {cpu:.3f} CPU-s per plan")
    return out


def label_shares(drivers: list[str], sizes: list[int], per_family: int,
                 report: Callable[[str], None] = print) -> dict[str, Any]:
    """The ``labels`` experiment (module docstring); ``out["n/driver"]`` = [states, changed, argmax == top]."""
    robot, out = load_robot("paper"), {}
    for driver in drivers:
        ecfg = ExpertConfig(**{**preset_dict("cpu-pilot")["expert"], "driver": driver})
        tot = np.zeros(3, dtype=int)
        for n in sizes:
            run, counts = runner(robot), np.zeros(3, dtype=int)
            for i, sc in enumerate(validation_scenes(robot, n, per_family)):
                ep = pilot_episode(run, robot, sc, ecfg, np.random.default_rng([n, i]))
                if not ep["labels"]:
                    continue
                with th.no_grad():
                    _, lg = _forward(run.policy, th.as_tensor(np.asarray(ep["obs"], np.float32)),
                                     th.as_tensor(np.asarray(ep["masks"], bool)))
                top = np.asarray(ep["cands"])[:, 0]
                counts += [len(top), ep["changed"], int((lg.argmax(1).numpy() == top).sum())]
            out[f"{n}/{driver}"], tot = counts.tolist(), tot + counts
            report(f"{n} fruits, labels {driver}: {counts[0]} labelled states, changed {counts[1] / counts[0]:.3f}, "
                   f"network argmax on the stored view == student's choice {counts[2] / counts[0]:.3f}")
        report(f"all sizes, labels {driver}: {tot[0]} labelled states, changed {tot[1]} ({tot[1] / tot[0]:.3f}), "
               f"argmax == student's choice {tot[2]} ({tot[2] / tot[0]:.3f})")
    return out


def main() -> None:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment", choices=("tokens", "globals", "hybrid", "gate", "teacher", "labels"))
    ap.add_argument("--sizes", default="100,200", help="fruit counts, comma-separated")
    ap.add_argument("--scenes", type=int, default=3, help="validation scenes per training family and size")
    ap.add_argument("--spec", required=True, help="the variants, comma-separated (module docstring)")
    ap.add_argument("--json", default=None, help="write every makespan here")
    a = ap.parse_args()
    specs, sizes = a.spec.split(","), [int(x) for x in a.sizes.split(",")]
    if a.experiment == "labels":
        out = label_shares(specs, sizes, a.scenes, lambda line: print(line, flush=True))
    else:
        out = measure(a.experiment, specs, sizes, a.scenes, lambda line: print(line, flush=True))
    if a.json:
        with open(a.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
