"""Expert iteration by rollouts: the pilot method as teacher, DAgger aggregation (issue 11).

Each round (``[expert]``, :class:`harvestplan.learning.expert_config.ExpertConfig`):

1. **The student drives.** Scenes of the training families, counts ``min_fruits..max_fruits``
   (log-uniform), on the paper's robot, ``apple12`` and random robots of 2-6 beams x 1-2 arms;
   at every decision the student's argmax is executed (DAgger: the labels are for the states
   the student itself reaches).
2. **Rollouts label.** On about ``label_states`` of those states per episode, each candidate
   decision (the student's ``top_k`` and greedy's choice, among the fruits the network sees)
   is committed on a copy of the simulator and completed by the student itself (greedy
   decoding; ``completion``: or by the greedy rule, the shorter of the two, or the mean of both
   and ``samples`` sampled student completions); its value is the makespan (a one-step lookahead, the pilot method: with student completions, one step of
   policy improvement). The label is the best candidate; the student's own choice keeps the
   label unless another candidate is shorter by ``tie_s``. With ``driver = "teacher"`` the
   episode then executes the label instead of the student's choice (the labels are those of
   the improved plan's own states, not DAgger's).
   The teacher is the student plus search, so the student can pass it.
3. **Refit** the same network on every labelled state of every round so far
   (:mod:`harvestplan.learning.expert_fit`: cross-entropy on the label, or on a soft target
   over the candidates from their makespans).
4. **Validate** on seeded scenes of the training families (25-200 fruits, paper robot and
   ``apple12``): the mean ``ppo / greedy`` makespan. The round with the lowest is the result.

Timing is the one simulator's (``Simulator.decide`` and the greedy rule's kernels). Labels are
saved in chunks (``OUT/expert/rNN/partKKK.npz``), the weights after each round as
``checkpoints/expert_rNN`` and ``last`` (whose ``expert_round`` lets ``--resume`` continue), the
scores in ``OUT/expert/state.json``. Same seed, same labels.
"""

from __future__ import annotations

import io
import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harvestplan import seeds
from harvestplan.errors import ConfigError
from harvestplan.learning.expert_config import ExpertConfig
from harvestplan.learning.expert_fit import fit
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
from harvestplan.planners.base import run_online
from harvestplan.planners.greedy import GreedyPlanner, greedy_plan
from harvestplan.planners.state import PlanningState
from harvestplan.robot.description import Robot
from harvestplan.robot.generators import random_robot
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import draw_reachable, make_scene
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator
from harvestplan.util.files import atomic_write_bytes, atomic_write_text

if TYPE_CHECKING:
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

log = logging.getLogger(__name__)
VAL_SIZES = (25, 50, 100, 200)
VAL_APPLE12_SIZES = (50, 100)
_ROBOTS: dict[str, Robot] = {}


def _builtin(name: str) -> Robot:
    if name not in _ROBOTS:
        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


def draw_task(rng: np.random.Generator, ecfg: ExpertConfig, families: tuple[str, ...]) -> tuple[Robot, Scene]:
    """One episode's robot and static scene (see the module docstring)."""
    u = rng.random()
    if u < ecfg.paper_share:
        robot = _builtin("paper")
    elif u < ecfg.paper_share + ecfg.apple12_share:
        robot = _builtin("apple12")
    else:
        robot = random_robot(rng, max_arms=2)
    lo, hi = math.log(ecfg.min_fruits), math.log(ecfg.max_fruits + 1)
    n = min(max(int(math.exp(rng.uniform(lo, hi))), ecfg.min_fruits), ecfg.max_fruits)
    kind = families[int(rng.integers(len(families)))]
    return robot, draw_reachable(robot, lambda: make_scene(robot, n, rng, kind))


def student_view(runner: PolicyRunner, sim: Simulator,
                 observed_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(obs [D], mask [n_max*M], rows)``: the flat training observation of what the network sees now.

    ``rows`` are the scene's fruits in the order of the observation's token slots (at most
    ``n_max``: the planner's token limit); the other slots are padding.
    """
    n = sim.num_fruits
    enc = runner.encoder(n)
    tok, glob = enc.encode_parts(sim, observed_m)
    rows = runner._rows(tok, n, enc.layout.num_groups)
    lay = runner._layout
    flat = np.zeros((lay.n_max, lay.fruit_feat), dtype=np.float32)
    flat[: len(rows)] = tok[rows]
    m = sim.available_mask()
    mask = np.zeros((lay.n_max, runner.M), dtype=bool)
    mask[: len(rows), : m.shape[1]] = m[rows]
    return np.concatenate([flat.ravel(), glob.astype(np.float32)]), mask.ravel(), rows


def candidate_actions(logits: np.ndarray, top_k: int, greedy_action: int) -> list[int]:
    """A labelled state's candidates (flat actions): the student's ``top_k`` visible ones, best first, then greedy's
    choice when the network sees it and it is not among them."""
    order = [int(a) for a in np.argsort(-logits, kind="stable")[:top_k] if np.isfinite(logits[a])]
    if np.isfinite(logits[greedy_action]) and greedy_action not in order:
        order.append(greedy_action)
    return order


def completion_values(runner: PolicyRunner, sim: Simulator, public: Scene, cands: list[tuple[int, int]],
                      completion: str = "both", samples: int = 0, sample_temp: float = 1.0,
                      rng: np.random.Generator | None = None) -> np.ndarray:
    """Makespan after each candidate decision, ``[len(cands)]``, completed as ``completion`` says.

    ``student``: the student's greedy decoding to the end; ``greedy``: the greedy rule's plan from
    that state; ``both``: the shorter of the two; ``mean``: the mean of the student's greedy
    decoding, the greedy rule and ``samples`` student completions sampled at ``sample_temp``
    (``rng`` draws them). All are timed by the one simulator.
    """
    if completion == "mean":
        return completion_matrix(runner, sim, public, cands, samples, sample_temp, rng).mean(axis=1)
    sims = _after(sim, cands)
    if completion == "greedy":
        return _greedy_values(sims, public)
    greedy_v = _greedy_values(sims, public) if completion == "both" else None
    student_v = _student_values(runner, sims, public)
    return student_v if greedy_v is None else np.minimum(greedy_v, student_v)


def completion_matrix(runner: PolicyRunner, sim: Simulator, public: Scene, cands: list[tuple[int, int]],
                      samples: int, sample_temp: float, rng: np.random.Generator | None) -> np.ndarray:
    """Every completion's makespan, ``[len(cands), 2 + samples]``.

    Columns: the student's greedy decoding, the greedy rule's plan, then ``samples`` student
    completions sampled at ``sample_temp`` (softmax of logits / temperature, drawn by ``rng``),
    all of one candidate's completions and every candidate's rolled out as one batch.
    """
    n = len(cands)
    if samples and rng is None:
        raise ConfigError("completion_matrix: sampled completions need a seeded rng; pass rng=")
    after = _after(sim, cands)
    rolled = after + [s.copy(record_trace=False) for s in after for _ in range(samples)]
    sample = np.zeros(len(rolled), dtype=bool)
    sample[n:] = True
    greedy = _greedy_values(after, public)  # before the student's rollouts advance ``after``
    student = _student_values(runner, rolled, public, sample, sample_temp, rng)
    cols = [student[:n], greedy]
    return np.column_stack(cols + ([student[n:].reshape(n, samples)] if samples else []))


def _after(sim: Simulator, cands: list[tuple[int, int]]) -> list[Simulator]:
    sims = []
    for f, a in cands:
        s = sim.copy(record_trace=False)
        s.decide(f, a)
        sims.append(s)
    return sims


def _student_values(runner: PolicyRunner, sims: list[Simulator], public: Scene, sample: np.ndarray | None = None,
                    temp: float = 1.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """Makespans of the sims completed by the student (argmax, or sampled at ``temp`` where ``sample``)."""
    sample = np.zeros(len(sims), dtype=bool) if sample is None else sample
    live = [i for i, s in enumerate(sims) if not s.done]
    while live:
        if sample[live].any():
            if rng is None:
                raise ValueError("sampled student rollouts need a generator (rng)")
            lg = runner.logits([sims[i] for i in live], public.observed_m)
            for i, row in zip(live, lg):
                sims[i].decide(*divmod(_draw(row, temp, rng) if sample[i] else int(np.argmax(row)), runner.M))
        else:
            for i, (f, a) in zip(live, runner.choose([sims[i] for i in live], public.observed_m, sample[live], None)):
                sims[i].decide(f, a)
        live = [i for i in live if not sims[i].done]
    return np.array([s.makespan_s + 1e3 * s.result().remaining for s in sims])


def _draw(logits: np.ndarray, temp: float, rng: np.random.Generator) -> int:
    p = np.exp((logits - logits.max()) / temp)
    c = np.cumsum(p)
    return int(min(np.searchsorted(c, rng.random() * c[-1], side="right"), len(c) - 1))


def _greedy_values(sims: list[Simulator], public: Scene) -> np.ndarray:
    return np.array([s.makespan_s if s.done else greedy_plan(PlanningState.from_simulator(s, public))[3] for s in sims])


def pilot_episode(runner: PolicyRunner, robot: Robot, scene: Scene, ecfg: ExpertConfig,
                  rng: np.random.Generator) -> dict[str, Any]:
    """Drive one episode with the student, labelling some states by rollouts; the samples and statistics."""
    sim = Simulator(robot, scene, record_trace=False)
    public = scene.public()
    greedy, M = GreedyPlanner(), runner.M
    p_label = min(1.0, ecfg.label_states / max(scene.num_fruits, 1))
    # spawned, not drawn: the episode's own stream (its states) is the same under every completion
    sample_rng = rng.spawn(1)[0] if ecfg.completion == "mean" else None
    obs, masks, labels, cands, vals_out, changed, gain_s = [], [], [], [], [], 0, 0.0
    while not sim.done:
        lg = runner.logits([sim], public.observed_m)[0]
        top = act = int(np.argmax(lg))
        if rng.random() < p_label:
            gf, ga = greedy.decide(sim, public, rng)
            order = candidate_actions(lg, ecfg.top_k, int(gf) * M + int(ga))
            vals = completion_values(runner, sim, public, [divmod(a, M) for a in order], ecfg.completion,
                                     ecfg.samples, ecfg.sample_temp, sample_rng)
            best = int(np.argmin(vals))
            label = order[best] if vals[best] < vals[0] - ecfg.tie_s else top
            act = label if ecfg.driver == "teacher" else top
            o, m, rows = student_view(runner, sim, public.observed_m)
            f, a = divmod(label, M)
            labels.append(int(np.flatnonzero(rows == f)[0]) * M + a)
            view = [int(np.flatnonzero(rows == c // M)[0]) * M + c % M for c in order]
            cands.append(view + [-1] * (ecfg.top_k + 1 - len(view)))
            vals_out.append(list(vals) + [np.nan] * (ecfg.top_k + 1 - len(view)))
            obs.append(o)
            masks.append(m)
            changed += label != top
            gain_s += float(vals[0] - vals[best])
        sim.decide(*divmod(act, M))
    return {"obs": obs, "masks": masks, "labels": labels, "cands": cands, "vals": vals_out, "changed": changed,
            "gain_s": gain_s, "makespan_s": sim.makespan_s}


def record_chunk(runner: PolicyRunner, ecfg: ExpertConfig, families: tuple[str, ...], rng: np.random.Generator,
                 episodes: int, dim: tuple[int, int], bar: Any = None,
                 should_stop: Callable[[], bool] = lambda: False) -> dict[str, np.ndarray]:
    """Label ``episodes`` student episodes; arrays ready for :func:`save_chunk`.

    ``bar``: a progress bar to advance. ``should_stop`` is asked before each episode; when True
    the chunk is dropped (KeyboardInterrupt): its seeded episodes are redone on resume.
    """
    obs, masks, labels, cands, vals, changed, gain = [], [], [], [], [], 0, 0.0
    for _ in range(episodes):
        if should_stop():
            raise KeyboardInterrupt
        robot, scene = draw_task(rng, ecfg, families)
        r = PolicyRunner(runner.policy, runner.meta, robot, max_tokens=runner.n_max)
        ep = pilot_episode(r, robot, scene, ecfg, rng)
        obs += ep["obs"]
        masks += ep["masks"]
        labels += ep["labels"]
        cands += ep["cands"]
        vals += ep["vals"]
        changed += ep["changed"]
        gain += ep["gain_s"]
        if bar is not None:
            bar.update(1)
    return {"obs": np.asarray(obs, np.float32).reshape(-1, dim[0]), "masks": np.asarray(masks, bool).reshape(-1, dim[1]),
            "labels": np.asarray(labels, np.int64), "cands": np.asarray(cands, np.int64).reshape(-1, ecfg.top_k + 1),
            "vals": np.asarray(vals, np.float32).reshape(-1, ecfg.top_k + 1), "changed": np.asarray(changed, np.int64),
            "gain_s": np.asarray(gain, np.float64)}


def save_chunk(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write a chunk of labels as a compressed ``.npz`` (atomically; read back without pickle)."""
    buf = io.BytesIO()
    save: Callable[..., None] = np.savez_compressed  # numpy's stub reads **arrays as its allow_pickle flag
    save(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_chunks(paths: list[Path]) -> dict[str, np.ndarray]:
    """Concatenate saved chunks (``allow_pickle=False``), candidates padded to the widest chunk's.

    A chunk saved before candidates were stored gets its label as the only candidate (value 0).
    """
    parts: list[dict[str, np.ndarray]] = []
    for path in paths:
        with np.load(path, allow_pickle=False) as z:
            part = {k: z[k] for k in ("obs", "masks", "labels")}
            if "cands" in z:
                part["cands"], part["vals"] = z["cands"], z["vals"]
            else:
                part["cands"], part["vals"] = part["labels"][:, None], np.zeros((len(part["labels"]), 1), np.float32)
            parts.append(part)
    width = max((p["cands"].shape[1] for p in parts), default=1)
    for p in parts:
        pad = width - p["cands"].shape[1]
        p["cands"] = np.pad(p["cands"], ((0, 0), (0, pad)), constant_values=-1)
        p["vals"] = np.pad(p["vals"], ((0, 0), (0, pad)), constant_values=np.nan)
    keys = ("obs", "masks", "labels", "cands", "vals")
    return {k: np.concatenate([p[k] for p in parts]) for k in keys}


def _changed(path: Path) -> int:
    with np.load(path, allow_pickle=False) as z:
        return int(z["changed"])


def _reference(policy: MaskableActorCriticPolicy, out_dir: Path) -> MaskableActorCriticPolicy:
    """The run's starting weights (``checkpoints/expert_r00``) in a copy of ``policy``: the KL anchor."""
    import copy

    from harvestplan.learning.policy_io import load_policy_file, load_state_into

    ref = copy.deepcopy(policy)
    load_state_into(ref, load_policy_file(out_dir / "checkpoints" / "expert_r00"))
    return ref


def validation_tasks(families: tuple[str, ...], ecfg: ExpertConfig) -> list[tuple[str, Robot, Scene]]:
    """Seeded validation scenes of the training families (never the benchmark's held-out ones or seeds)."""
    out = []
    for name, sizes in (("paper", VAL_SIZES), ("apple12", VAL_APPLE12_SIZES)):
        robot = _builtin(name)
        for n in (n for n in sizes if n <= ecfg.val_max_fruits):
            for fam in families:
                for i in range(ecfg.val_scenes):
                    rng = seeds.validation_rng(i, n)
                    out.append((f"{name}/{fam}/{n}/{i}", robot, make_scene(robot, n, rng, fam)))
    return out


def validate(policy: MaskableActorCriticPolicy, meta: dict[str, Any], tasks: list[tuple[str, Robot, Scene]],
             greedy_s: dict[str, float]) -> float:
    """Mean ``ppo / greedy`` makespan over the tasks (greedy's makespans cached in ``greedy_s``)."""
    ratios = []
    for key, robot, scene in tasks:
        if key not in greedy_s:
            greedy_s[key] = run_online(GreedyPlanner(), robot, scene, seed=0).result.makespan_s
        runner = PolicyRunner(policy, meta, robot, max_tokens=int(meta["layout"]["n_max"]))
        span = run_online(PPOPlanner(runner=runner), robot, scene, seed=0).result.makespan_s
        ratios.append(span / greedy_s[key])
    return float(np.mean(ratios))


def run_expert(model: Any, cfg: Any, robot: Robot, cb: Any, start_round: int,
               deadline: Callable[[], bool] = lambda: False) -> None:
    """The rounds of the module docstring, from ``start_round`` (the weights in ``model`` are that round's).

    ``deadline()`` is checked before each episode: when True the run stops (KeyboardInterrupt)
    with every finished chunk saved, so ``--resume`` continues the round.
    """
    from harvestplan.learning.policy_io import load_policy_file, load_state_into
    from harvestplan.learning.presets import TRAIN_FAMILIES

    ecfg: ExpertConfig = cfg.expert
    folder = cb.out_dir / "expert"
    folder.mkdir(parents=True, exist_ok=True)
    state_path = folder / "state.json"
    state = json.loads(state_path.read_text(encoding="utf-8")) if state_path.is_file() else {"scores": {}, "greedy_s": {}}
    families = tuple(cfg.stages[-1].families) or TRAIN_FAMILIES
    tasks = validation_tasks(families, ecfg)
    policy, meta = model.policy, cb.meta
    lay = meta["layout"]
    dim = (int(lay["n_max"]) * int(lay["fruit_feat"]) + int(lay["global_feat"]), int(lay["n_max"]) * int(lay["max_arms"]))

    def finish_round(r: int, extra: dict[str, Any]) -> None:
        score = validate(policy, meta, tasks, state["greedy_s"])
        state["scores"][str(r)] = {"val_ppo_over_greedy": score, **extra}
        cb.meta = {**cb.meta, "expert_round": r, "expert_scores": {k: v["val_ppo_over_greedy"]
                                                                    for k, v in state["scores"].items()}}
        cb.save(f"expert_r{r:02d}", with_optimizer=False)
        cb.save("last", with_optimizer=True)
        atomic_write_text(state_path, json.dumps(state, indent=1, sort_keys=True))
        log.info("expert round %d: validation ppo/greedy %.4f %s", r, score, extra)
        model.logger.record("expert/val_ppo_over_greedy", score)
        model.logger.dump(r)

    if str(start_round) not in state["scores"]:
        finish_round(start_round, {})
    for r in range(start_round + 1, ecfg.rounds + 1):
        t0 = time.process_time()
        paths = []
        bar = None
        if cb.progress:
            from tqdm import tqdm

            bar = tqdm(total=ecfg.episodes, desc=f"expert round {r}/{ecfg.rounds}", unit="episode", dynamic_ncols=True)
        for k, first in enumerate(range(0, ecfg.episodes, ecfg.chunk)):
            path = folder / f"r{r:02d}" / f"part{k:03d}.npz"
            if not path.exists():
                runner = PolicyRunner(policy, meta, robot, max_tokens=int(lay["n_max"]))
                arrays = record_chunk(runner, ecfg, families, seeds.expert_rng(cfg.seed, r, k),
                                      min(ecfg.chunk, ecfg.episodes - first), dim, bar, deadline)
                path.parent.mkdir(parents=True, exist_ok=True)
                save_chunk(path, arrays)
                cb.ledger.mark(f"expert-record-r{r}", 0)  # one row per chunk: a killed run loses at most one
                log.info("expert round %d: %d/%d episodes labelled (%d labels, %d changed, mean gain %.2f s)", r,
                         min(first + ecfg.chunk, ecfg.episodes), ecfg.episodes, len(arrays["labels"]),
                         int(arrays["changed"]), float(arrays["gain_s"]) / max(len(arrays["labels"]), 1))
            elif bar is not None:
                bar.update(min(ecfg.chunk, ecfg.episodes - first))
            paths.append(path)
        if bar is not None:
            bar.close()
        everything = sorted(folder.glob("r*/part*.npz"))
        data = load_chunks([p for p in everything if int(p.parent.name[1:]) <= r])
        stats = fit(policy, data, ecfg, seed=cfg.seed + r, reference=_reference(policy, cb.out_dir) if ecfg.kl_coef else None)
        changed = sum(_changed(p) for p in paths)
        finish_round(r, {"labels": int(len(data["labels"])), "changed_this_round": changed,
                         "fit_accuracy": stats["label_accuracy"], "fit_best_accuracy": stats["accuracy"],
                         **{k: v for k, v in stats.items() if k.startswith("holdout_")}, "record_fit_cpu_s": time.process_time() - t0})
        cb.ledger.mark(f"expert-fit-r{r}", 0)
    best = min(state["scores"], key=lambda k: (state["scores"][k]["val_ppo_over_greedy"], int(k)))
    load_state_into(policy, load_policy_file(cb.out_dir / "checkpoints" / f"expert_r{int(best):02d}"))
    cb.meta = {**cb.meta, "expert_best_round": int(best)}
    log.info("expert iteration: best round %s (validation ppo/greedy %.4f)", best,
             state["scores"][best]["val_ppo_over_greedy"])
