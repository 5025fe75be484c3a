"""A learned value in a one-step lookahead (issue 11, session 12): labelled states, the fit, offline regret, plans.

    python benchmarks/bench_value_lookahead.py data    OUT/val   --split val   --sizes 25,50,100,200 --scenes 3
    python benchmarks/bench_value_lookahead.py data    OUT/train --split train --sizes 200,100,150,50,25 --scenes 6
    python benchmarks/bench_value_lookahead.py train   OUT/value --data OUT/train --val OUT/val --epochs 8
    python benchmarks/bench_value_lookahead.py offline OUT/val   --value OUT/value
    python benchmarks/bench_value_lookahead.py ceiling --sizes 25,50,100,200 --scenes 2
    python benchmarks/bench_value_lookahead.py horizon --value OUT/value --sizes 100,200 --scenes 2 --k 0,5,10,20,40
    python benchmarks/bench_value_lookahead.py plan    --value OUT/value --sizes 25,50,100,200 --scenes 1 --k 0,2,3,4
    python benchmarks/bench_value_lookahead.py plan    --value OUT/value --sizes 100 --scenes 3 --k 0,2,3,4 --dynamic

* ``data``: student episodes on the training families (paper robot, static), ``--scenes`` per
  family and size; ``--split val`` takes the validation scenes (``seeds.validation_rng(i, n)``,
  those expert iteration validates on), ``--split train`` seeded others (``--seed``). Every state's
  target is exact (:mod:`harvestplan.learning.value_fit`). One ``.npz`` part per size, skipped when
  it exists (resumable).
* ``train``: :class:`ValueNet` from the shipped policy's network, ``fit_value`` on every part of
  ``--data``; after each epoch the held-out RMSE of the remaining makespan on ``--val``'s on-policy
  states and the offline regret; writes the value file ``OUT`` (safetensors + JSON).
* ``offline``: the regret over the sibling groups (the chosen candidate's exact makespan over the
  best), per size, of (a) the student's argmax, (b) argmin ``t(s') + V(s')`` with the shipped
  policy's own critic (its value head; ``V`` = -value / (0.05 x 0.1 per s), gamma 1, and a
  least-squares calibration of that scale), (c) with ``--value``; and of the myopic ``t(s')`` alone.
* ``ceiling``: how predictable the sibling makespans are at all: on the same kind of labelled
  states (validation scenes), the regret against the student's exact completions of choosing by
  another exact completion of the same candidates: the greedy rule's plan, and the student with a
  token window of 40 instead of 50 (an almost identical policy); and the correlation of the
  centred sibling makespans. A value of the state cannot beat the better of the two by much.
* ``horizon``: the candidates of the same kind of labelled states judged by ``H`` student steps and then the value,
  ``t(s_H) + V(s_H)``, for each ``H`` of ``--k`` (H = 0 is the lookahead's rule; H to the end is the teacher's):
  the regret against the exact completions, how much rollout the value saves.
* ``plan``: ``ppo`` with ``lookahead = k`` on the validation scenes (``--scenes`` per family), mean
  ``/ greedy`` and ``/ ppo``, its standard error, fruits left, and CPU per plan (one thread);
  ``--dynamic``: the same scenes with the paper's retries (each fruit 2 attempts with p = 0.2, seeded).
Deterministic (seeded scenes, no wall-clock budget); only the CPU times depend on the load.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Iterator
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from harvestplan import seeds  # noqa: E402
from harvestplan.learning.expert import _after, _greedy_values, _student_values, candidate_actions  # noqa: E402
from harvestplan.learning.policy_files import load_policy  # noqa: E402
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner  # noqa: E402
from harvestplan.learning.presets import TRAIN_FAMILIES  # noqa: E402
from harvestplan.learning.value_fit import ValueData, fit_value, lookahead_regret, predict, value_episode  # noqa: E402
from harvestplan.learning.value_lookahead import predicted_makespans  # noqa: E402
from harvestplan.learning.value_net import ValueNet, load_value, pad_tokens, save_value, value_meta  # noqa: E402
from harvestplan.planners.base import run_online  # noqa: E402
from harvestplan.planners.greedy import GreedyPlanner  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.io import load_robot  # noqa: E402
from harvestplan.scene.generators import make_scene, with_retries  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402
from harvestplan.sim.simulator import Simulator  # noqa: E402

REWARD_PER_S = 0.05 * 0.1  # the shipped policy's reward scale times the time reward per second


def load_parts(folder: Path) -> ValueData:
    """Every ``part_*.npz`` of a ``data`` folder, in name order."""
    arrays = []
    for p in sorted(folder.glob("part_*.npz")):
        with np.load(p, allow_pickle=False) as z:
            arrays.append({k: z[k] for k in z.files})
    if not arrays:
        raise SystemExit(f"no part_*.npz under {folder}: run the data command first")
    return ValueData.from_arrays(arrays)


def cmd_data(a: argparse.Namespace) -> None:
    """Label student episodes, one part per size."""
    th.set_num_threads(1)
    robot = load_robot("paper")
    module, meta = load_policy(None)
    run = PolicyRunner(module, meta, robot, max_tokens=int(meta["layout"]["n_max"]))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for n in (int(x) for x in a.sizes.split(",")):
        path = out / f"part_{n:04d}.npz"
        if path.exists():
            continue
        data, gid, c0 = ValueData(), 0, time.process_time()
        for fi, fam in enumerate(TRAIN_FAMILIES):
            for i in range(a.scenes):
                rng = seeds.validation_rng(i, n) if a.split == "val" else np.random.default_rng([a.seed, n, fi, i])
                scene = make_scene(robot, n, rng, fam)
                gid = value_episode(run, robot, scene, np.random.default_rng([a.seed + 1, n, fi, i]), data, gid)
        np.savez_compressed(path, **data.to_arrays())
        print(f"{n} fruits: {len(data.rows)} states, {gid} sibling groups, {time.process_time() - c0:.0f} CPU-s",
              flush=True)


def critic_scores(val: ValueData) -> np.ndarray:
    """The shipped policy's critic on every state of ``val``: predicted remaining seconds (uncalibrated)."""
    module, _ = load_policy(None)
    net = module.fruit_net
    out = np.zeros(len(val.rows))
    with th.inference_mode():
        for s in range(0, len(out), 64):
            idx = range(s, min(s + 64, len(out)))
            tok = th.as_tensor(pad_tokens([val.tokens[i] for i in idx], net.F))
            _, lat = net(tok, th.as_tensor(np.stack([val.glob[i] for i in idx])))
            out[s:s + len(idx)] = module.value_net(lat)[:, 0].numpy()
    return out


def regret_lines(val: ValueData, scores: dict[str, np.ndarray]) -> None:
    """Print the regret table: one row per size, one column per score."""
    tables = {k: lookahead_regret(val, v) for k, v in scores.items()}
    print("fruits | groups | student argmax | " + " | ".join(f"{k} (se of the difference)" for k in scores))
    for n in sorted(tables[next(iter(tables))]):
        own, _, cnt, _ = tables[next(iter(tables))][n]
        print(f"{n} | {cnt} | {own:.2f} | " + " | ".join(f"{tables[k][n][1]:.2f} ({tables[k][n][3]:.2f})" for k in scores))


def cmd_offline(a: argparse.Namespace) -> None:
    """The offline regret table of the module docstring."""
    val = load_parts(Path(a.out))
    now, target, on = val.column("now_s"), val.column("target"), val.column("group") < 0
    crit = critic_scores(val)
    slope = float(np.polyfit(crit[on], target[on] * 10.0, 1)[0])
    scores = {"myopic t(s')": now, "critic": now - crit / REWARD_PER_S, "critic calibrated": now + slope * crit}
    if a.value:
        model, _ = load_value(a.value, load_robot("paper"))
        v = predict(model, val, np.arange(len(val.rows)))
        scores["value"] = now + 10.0 * v
        size = val.column("size")
        for n in np.unique(size):
            m = on & (size == n)
            print(f"{int(n)} fruits: held-out RMSE of V {10 * np.sqrt(np.mean((v[m] - target[m]) ** 2)):.1f} s "
                  f"({int(m.sum())} on-policy states, mean remaining {10 * target[m].mean():.0f} s)")
    print(f"critic calibration: remaining_s = {slope:.1f} x value + c (uncalibrated scale {-1 / REWARD_PER_S:.0f})")
    regret_lines(val, scores)


def cmd_train(a: argparse.Namespace) -> None:
    """Fit a value network and write the value file."""
    th.set_num_threads(a.threads)
    train, val = load_parts(Path(a.data)), load_parts(Path(a.val))
    module, meta = load_policy(None)
    model = ValueNet(module.fruit_net)
    idx = np.arange(len(val.rows))
    on, size, target, now = val.column("group") < 0, val.column("size"), val.column("target"), val.column("now_s")

    def log(ep: int, st: dict[str, float]) -> None:
        v = predict(model, val, idx)
        rmse = {int(n): round(10 * float(np.sqrt(np.mean((v - target)[on & (size == n)] ** 2))), 1) for n in np.unique(size)}
        reg = {n: round(r[1], 2) for n, r in lookahead_regret(val, now + 10.0 * v).items()}
        print(f"epoch {ep}: huber {st['huber']:.3f} pair {st['pair']:.4f}; held-out RMSE s {rmse}; regret s {reg}",
              flush=True)

    print(f"{len(train.rows)} training states, {len(val.rows)} held-out", flush=True)
    c0 = time.process_time()
    fit_value(model, train, a.epochs, a.seed, a.pair_weight, a.lr, log=log)
    save_value(a.out, model, value_meta(meta, {"epochs": a.epochs, "seed": a.seed, "pair_weight": a.pair_weight,
                                               "lr": a.lr, "states": len(train.rows), "data": str(a.data)}))
    print(f"wrote {a.out} ({time.process_time() - c0:.0f} CPU-s)")


def _sibling_groups(run: PolicyRunner, robot: Robot, n: int, scenes: int
                    ) -> Iterator[tuple[Simulator, Scene, list[tuple[int, int]]]]:
    """The student drives the validation scenes of ``n`` fruits; at about 20 states per episode, the state with its
    candidates (the student's top 3 and greedy's choice, as expert iteration labels them)."""
    greedy = GreedyPlanner()
    for fi, fam in enumerate(TRAIN_FAMILIES):
        for i in range(scenes):
            scene = make_scene(robot, n, seeds.validation_rng(i, n), fam)
            sim, pub, rng = Simulator(robot, scene, record_trace=False), scene.public(), np.random.default_rng([n, fi, i])
            while not sim.done:
                lg = run.logits([sim], pub.observed_m)[0]
                if rng.random() < min(1.0, 20 / n):
                    gf, ga = greedy.decide(sim, pub, rng)
                    order = candidate_actions(lg, 3, int(gf) * run.M + int(ga))
                    if len(order) > 1:
                        yield sim, pub, [divmod(x, run.M) for x in order]
                sim.decide(*divmod(int(np.argmax(lg)), run.M))


def cmd_ceiling(a: argparse.Namespace) -> None:
    """Regret of choosing the candidates by other exact completions (module docstring)."""
    th.set_num_threads(1)
    robot = load_robot("paper")
    module, meta = load_policy(None)
    run, run40 = (PolicyRunner(module, meta, robot, max_tokens=k) for k in (50, 40))
    print("fruits | groups | student argmax | by greedy completion | by window-40 student | corr greedy | corr window-40")
    for n in (int(x) for x in a.sizes.split(",")):
        reg, cent = [], []
        for sim, pub, cands in _sibling_groups(run, robot, n, a.scenes):
            q = _student_values(run, _after(sim, cands), pub)
            qg = _greedy_values(_after(sim, cands), pub)
            q40 = _student_values(run40, _after(sim, cands), pub)
            reg.append([q[0] - q.min(), q[np.argmin(qg)] - q.min(), q[np.argmin(q40)] - q.min()])
            cent += [(x, y, z) for x, y, z in zip(q - q.mean(), qg - qg.mean(), q40 - q40.mean())]
        r, c = np.mean(reg, axis=0), np.array(cent)
        print(f"{n} | {len(reg)} | {r[0]:.2f} | {r[1]:.2f} | {r[2]:.2f} | {np.corrcoef(c[:, 0], c[:, 1])[0, 1]:.2f} | "
              f"{np.corrcoef(c[:, 0], c[:, 2])[0, 1]:.2f}", flush=True)


def _rolled(run: PolicyRunner, sims: list[Simulator], pub: Scene, steps: int) -> None:
    """Advance each sim by ``steps`` student decisions (argmax; fewer where it finishes)."""
    for _ in range(steps):
        live = [s for s in sims if not s.done]
        if not live:
            return
        for s, (f, arm) in zip(live, run.choose(live, pub.observed_m, np.zeros(len(live), bool), None)):
            s.decide(f, arm)


def cmd_horizon(a: argparse.Namespace) -> None:
    """Regret of H student steps then the value, ``t(s_H) + V(s_H)``, for each H of ``--k`` (H = 0: the lookahead)."""
    th.set_num_threads(1)
    robot = load_robot("paper")
    module, meta = load_policy(None)
    run = PolicyRunner(module, meta, robot, max_tokens=50)
    value, _ = load_value(a.value, robot)
    horizons = [int(x) for x in a.k.split(",")]
    print("fruits | groups | student argmax | " + " | ".join(f"H = {h}" for h in horizons))
    for n in (int(x) for x in a.sizes.split(",")):
        reg = []
        for sim, pub, cands in _sibling_groups(run, robot, n, a.scenes):
            q = _student_values(run, _after(sim, cands), pub)
            row = [q[0] - q.min()]
            for h in horizons:
                after = _after(sim, cands)
                _rolled(run, after, pub, h)
                row.append(q[int(np.argmin(predicted_makespans(run, value, after, pub.observed_m)))] - q.min())
            reg.append(row)
        r = np.mean(reg, axis=0)
        print(f"{n} | {len(reg)} | {r[0]:.2f} | " + " | ".join(f"{x:.2f}" for x in r[1:]), flush=True)


def cmd_plan(a: argparse.Namespace) -> None:
    """``ppo`` with each lookahead k on the validation scenes (``--dynamic``: with the paper's retries, p = 0.2)."""
    th.set_num_threads(1)
    robot = load_robot("paper")
    for n in (int(x) for x in a.sizes.split(",")):
        scenes = [make_scene(robot, n, seeds.validation_rng(i, n), f) for f in TRAIN_FAMILIES for i in range(a.scenes)]
        if a.dynamic:
            scenes = [with_retries(s, np.random.default_rng([7, n, j])) for j, s in enumerate(scenes)]
        greedy = np.array([run_online(GreedyPlanner(), robot, s, seed=0).result.makespan_s for s in scenes])
        ppo = np.array([run_online(PPOPlanner(), robot, s, seed=0).result.makespan_s for s in scenes])
        print(f"{n} fruits, {len(scenes)} scenes: ppo / greedy {np.mean(ppo / greedy):.4f}", flush=True)
        for k in (int(x) for x in a.k.split(",")):
            p = PPOPlanner(lookahead=k, value=a.value)
            run_online(p, robot, scenes[0], seed=0)  # loads and compiles outside the clock
            c0 = time.process_time()
            res = [run_online(p, robot, s, seed=0).result for s in scenes]
            cpu = (time.process_time() - c0) / len(scenes)
            ms = np.array([r.makespan_s for r in res])
            r = ms / greedy
            print(f"{n} fruits, lookahead {k}: / greedy {r.mean():.4f} (se {r.std() / np.sqrt(len(r)):.4f}), "
                  f"/ ppo {np.mean(ms / ppo):.4f}, fruits left {sum(x.remaining for x in res)}, "
                  f"{cpu:.3f} CPU-s per plan", flush=True)


def main() -> None:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("command", choices=("data", "train", "offline", "ceiling", "horizon", "plan"))
    ap.add_argument("out", nargs="?", default="", help="data folder (data, offline) or value file stem (train)")
    ap.add_argument("--split", choices=("train", "val"), default="train")
    ap.add_argument("--sizes", default="100,200", help="fruit counts, comma-separated")
    ap.add_argument("--scenes", type=int, default=3, help="scenes per training family and size")
    ap.add_argument("--seed", type=int, default=100)
    ap.add_argument("--data", default="", help="train: a data folder of the training split")
    ap.add_argument("--val", default="", help="train: a data folder of the validation split")
    ap.add_argument("--value", default="", help="offline / plan: a value file")
    ap.add_argument("--epochs", type=int, default=8)
    ap.add_argument("--pair-weight", type=float, default=1.0)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--k", default="0,2,3,4", help="plan: lookahead values, comma-separated")
    ap.add_argument("--dynamic", action="store_true", help="plan: the paper's retries (2 attempts with p = 0.2)")
    a = ap.parse_args()
    {"data": cmd_data, "train": cmd_train, "offline": cmd_offline, "ceiling": cmd_ceiling, "horizon": cmd_horizon, "plan": cmd_plan}[a.command](a)


if __name__ == "__main__":
    main()
