"""Training: optional behaviour cloning, then MaskablePPO through the curriculum, with resume.

    harvestplan train --preset cpu --out runs/cpu            # or --config my.toml (the one entry point)
    harvestplan train --preset cpu --out runs/cpu --resume   # after an interruption (Ctrl-C or SIGTERM)

Reads top to bottom: build the env copies and the model, restore ``checkpoints/last`` when
resuming (the step count continues) or clone the teacher when asked, then learn. A callback
switches curriculum stages, logs to TensorBoard (``charts/``: every reward term per episode,
makespan, remaining fruits, episode length, return, held-out evaluations, steps/s;
``losses/``: PPO's losses, KL, clip fraction, entropy; ``bc/``: the cloning phase), shows a
progress bar, evaluates on held-out seeded scenes (``eval.csv`` too), and writes checkpoints
atomically: ``last`` (with the optimizer, for resuming) and ``best`` (best evaluation).
"""

from __future__ import annotations

import csv
import json
import logging
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from sb3_contrib import MaskablePPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, KVWriter, Logger, TensorBoardOutputFormat
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from harvestplan import seeds
from harvestplan.errors import PolicyFileError
from harvestplan.game.reward import TERM_NAMES
from harvestplan.learning.config import TrainConfig, config_to_toml
from harvestplan.learning.curriculum import LearningEnv, held_out_scenes
from harvestplan.learning.extractors import policy_spec
from harvestplan.learning.features import FeatureLayout
from harvestplan.learning.ledger import CpuLedger
from harvestplan.learning.policy_io import (
    PolicyFile,
    load_optimizer_state,
    load_policy_file,
    load_state_into,
    robot_hash,
    save_policy,
)
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
from harvestplan.planners.base import run_online
from harvestplan.robot.description import Robot
from harvestplan.robot.io import load_robot
from harvestplan.util.files import atomic_write_text

log = logging.getLogger(__name__)
REMAINING_PENALTY_S = 30.0  # evaluation score = mean makespan + this * mean remaining fruits


@dataclass(frozen=True)
class TrainResult:
    """What a run produced: checkpoint stems, final step count, last and best evaluation scores."""

    last: Path
    best: Path
    steps: int
    last_score: float
    best_score: float


class _RenameTags(KVWriter):
    """TensorBoard writer that files SB3's ``train/`` keys under ``losses/`` and the rest under ``charts/``."""

    def __init__(self, folder: str) -> None:
        self.inner = TensorBoardOutputFormat(folder)

    @staticmethod
    def _tag(key: str) -> str:
        head, _, tail = key.partition("/")
        if head == "train":
            return f"losses/{tail}"
        if head in ("time", "rollout"):
            return f"charts/{tail}"
        return key

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, Any], step: int = 0) -> None:
        self.inner.write({self._tag(k): v for k, v in key_values.items()},
                         {self._tag(k): v for k, v in key_excluded.items()}, step)

    def close(self) -> None:
        self.inner.close()


def base_meta(cfg: TrainConfig, robot: Robot) -> dict[str, Any]:
    """The JSON metadata every checkpoint of this run carries."""
    if cfg.observation == "game":
        from harvestplan.learning.game_obs import game_layout_dict

        lay = game_layout_dict(robot, cfg.n_max)
    else:
        lay = FeatureLayout.for_robot(robot, cfg.n_max).to_dict()
    net = {k: v for k, v in cfg.net.__dict__.items()}
    return {"network": cfg.network, "observation": cfg.observation, "net": net, "layout": lay, "n_max": cfg.n_max,
            "robot_name": robot.name,
            "robot_hash": robot_hash(robot), "config": cfg.to_dict(), "gamma": cfg.ppo.gamma}


def evaluate(runner: PolicyRunner, robot: Robot, cfg: TrainConfig) -> dict[str, float]:
    """Greedy decoding on the held-out scenes (half 25, half 50 fruits; static and dynamic)."""
    k = max(cfg.eval_scenes // 2, 1)
    out: dict[str, float] = {}
    if cfg.observation == "game":
        from harvestplan.learning.game_obs import evaluate_game

        sets = {("dynamic" if dyn else "static"): [sc for n in (min(25, cfg.n_max), min(50, cfg.n_max))
                                                    for sc in held_out_scenes(robot, n, k, first_seed=cfg.eval_seed,
                                                                              dynamic=dyn)]
                for dyn in (False, True)}
        out = evaluate_game(runner.policy, robot, sets, cfg.n_max)
        out["eval_score"] = out["eval_static_makespan_s"] + REMAINING_PENALTY_S * out["eval_dynamic_remaining"]
        return out
    for dyn in (False, True):
        spans, rem = [], []
        for n in (25, min(50, cfg.n_max)):
            for sc in held_out_scenes(robot, n, k, first_seed=cfg.eval_seed, dynamic=dyn):
                res = run_online(PPOPlanner(runner=runner), robot, sc, seed=0).result
                spans.append(res.makespan_s)
                rem.append(res.remaining)
        tag = "dynamic" if dyn else "static"
        out[f"eval_{tag}_makespan_s"] = float(np.mean(spans))
        out[f"eval_{tag}_remaining"] = float(np.mean(rem))
    out["eval_score"] = out["eval_static_makespan_s"] + REMAINING_PENALTY_S * out["eval_dynamic_remaining"]
    return out


class HarvestCallback(BaseCallback):
    """Stages, episode metrics, evaluations, checkpoints, progress bar and a wall-clock limit."""

    def __init__(self, cfg: TrainConfig, robot: Robot, out_dir: Path, meta: dict[str, Any], *, start_step: int,
                 best_score: float, progress: bool, max_wall_s: float | None) -> None:
        super().__init__()
        self.cfg, self.robot, self.out_dir, self.meta = cfg, robot, out_dir, meta
        self.start_step, self.best_score, self.last_score = start_step, best_score, float("inf")
        self.progress, self.max_wall_s = progress, max_wall_s
        self.stage_idx = cfg.stage_at(start_step)[0]
        self.next_eval = (start_step // cfg.eval_every_steps + 1) * cfg.eval_every_steps
        self.next_ckpt = (start_step // cfg.checkpoint_every_steps + 1) * cfg.checkpoint_every_steps
        self._bar: Any = None
        self._t0 = time.perf_counter()
        self.ledger = CpuLedger(out_dir / "timing.csv")

    def _on_training_start(self) -> None:
        n = self.training_env.num_envs
        self._ret = np.zeros(n)
        self._terms = np.zeros((n, len(TERM_NAMES)))
        self._t0 = time.perf_counter()
        if self.progress:
            from tqdm import tqdm

            self._bar = tqdm(total=self.cfg.total_steps, initial=self.start_step, unit="step", dynamic_ncols=True)

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, info in enumerate(infos):
            self._terms[i] += [info.get(k, 0.0) for k in TERM_NAMES]
            self._ret[i] += sum(info.get(k, 0.0) for k in TERM_NAMES)  # unscaled env reward
            if dones[i]:
                m = info.get("metrics", {})
                self.logger.record_mean("charts/makespan_s", m.get("makespan_s", np.nan))
                self.logger.record_mean("charts/remaining", m.get("remaining", np.nan))
                self.logger.record_mean("charts/episode_length", m.get("steps", np.nan))
                self.logger.record_mean("charts/episode_return", self._ret[i])
                for k, name in enumerate(TERM_NAMES):
                    self.logger.record_mean(f"charts/{name}", self._terms[i, k])
                self._ret[i], self._terms[i] = 0.0, 0.0
        if self._bar is not None:
            self._bar.update(self.training_env.num_envs)
        step = self.num_timesteps
        idx, stage = self.cfg.stage_at(step)
        if idx != self.stage_idx:
            self.stage_idx = idx
            self.training_env.env_method("set_stage", stage)
            log.info("step %d: curriculum stage %d (%s)", step, idx + 1, stage.name)
        self.logger.record("charts/stage", idx + 1)
        if step >= self.next_eval:
            self.next_eval += self.cfg.eval_every_steps
            self.run_eval()
        if step >= self.next_ckpt:
            self.next_ckpt += self.cfg.checkpoint_every_steps
            self.save("last", with_optimizer=True)
            self.ledger.mark("ppo", step)
            snap = self.cfg.snapshot_every_steps
            if snap and step // snap > (step - self.training_env.num_envs) // snap:
                self.save(f"step_{step:010d}", with_optimizer=False)
        elapsed = time.perf_counter() - self._t0
        self.logger.record("charts/steps_per_s", (step - self.start_step) / max(elapsed, 1e-9))
        return self.max_wall_s is None or elapsed < self.max_wall_s

    def run_eval(self) -> dict[str, float]:
        """Evaluate the current policy; keep it as ``best`` when it scores best."""
        res = evaluate(PolicyRunner(self.model.policy, self.meta, self.robot), self.robot, self.cfg)
        step = self.num_timesteps
        for k, v in res.items():
            self.logger.record(f"charts/{k}", v)
        self.last_score = res["eval_score"]
        improved = res["eval_score"] < self.best_score
        if improved:
            self.best_score = res["eval_score"]
            self.save("best", with_optimizer=False)
        write_eval_row(self.out_dir / "eval.csv", step, res)
        log.info("step %d: eval %s%s", step, {k: round(v, 2) for k, v in res.items()}, " (best)" if improved else "")
        return res

    def save(self, name: str, *, with_optimizer: bool) -> Path:
        """Write checkpoint ``name`` (atomically)."""
        meta = {**self.meta, "step": int(self.num_timesteps), "stage": self.stage_idx, "best_score": self.best_score,
                "last_score": self.last_score}
        opt = self.model.policy.optimizer if with_optimizer else None
        return save_policy(self.out_dir / "checkpoints" / name, self.model.policy, meta, opt)

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()


def write_eval_row(path: Path, step: int, res: dict[str, float]) -> None:
    """Append one evaluation to ``eval.csv`` (header on first write)."""
    new = not path.exists()
    with path.open("a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(["step", *res])
        w.writerow([step, *(f"{v:.4f}" for v in res.values())])


def make_model(cfg: TrainConfig, robot: Robot, stage_idx: int, env_seed: int, log_dir: Path | None) -> MaskablePPO:
    """MaskablePPO over ``cfg.ppo.n_envs`` copies of :class:`LearningEnv`."""
    stage = cfg.stages[stage_idx]
    fns = [lambda i=i: LearningEnv(robot, cfg.n_max, stage, seed=seeds.env_copy_seed(env_seed, i), layout_seed=cfg.seed,
                                   reward_scale=cfg.ppo.reward_scale, observation=cfg.observation)
           for i in range(cfg.ppo.n_envs)]
    venv = SubprocVecEnv(fns) if cfg.vec_env == "subproc" else DummyVecEnv(fns)
    cls, kw = policy_spec(cfg.network, base_meta(cfg, robot)["layout"], cfg.net.__dict__)
    p = cfg.ppo
    model = MaskablePPO(cls, venv, policy_kwargs=kw, learning_rate=p.learning_rate, gamma=p.gamma, n_steps=p.n_steps,
                        batch_size=p.batch_size, n_epochs=p.n_epochs, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
                        ent_coef=p.ent_coef, vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm,
                        target_kl=p.target_kl or None, clip_range_vf=p.clip_range_vf or None,
                        seed=seeds.ppo_seed(cfg.seed, env_seed), device=cfg.device, verbose=0)
    if log_dir is not None:
        model.set_logger(Logger(str(log_dir), [_RenameTags(str(log_dir)), CSVOutputFormat(str(log_dir / "progress.csv"))]))
    return model


def _existing_best_score(best: Path) -> float:
    """The score of an existing ``best`` checkpoint (inf when there is none): ``best`` is only replaced by a better one."""
    jp = best.with_suffix(".json")
    if not jp.is_file():
        return float("inf")
    try:
        score = json.loads(jp.read_text(encoding="utf-8")).get("best_score")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as exc:
        raise PolicyFileError(f"{jp} exists but cannot be read ({exc}); move it away before training into this folder") from None
    if isinstance(score, bool) or not isinstance(score, (int, float)) or score != score:
        raise PolicyFileError(f"{jp} has no usable best_score; move it away before training into this folder")
    return float(score)


def train(cfg: TrainConfig, out_dir: str | Path, *, resume: bool = False, threads: int = 1, progress: bool = True,
          max_wall_s: float | None = None) -> TrainResult:
    """Run (or resume) a training; see the module docstring. Checkpoints go to ``out_dir/checkpoints``."""
    out = Path(out_dir)
    th.set_num_threads(int(threads))
    # SB3's masked categorical re-validates its logits at every forward (about 10 % of a paper-method
    # rollout on one core, docs/benchmarks.md issue 12); the checks only raise on NaN, they change no number
    th.distributions.Distribution.set_default_validate_args(False)
    robot = load_robot(cfg.robot)
    meta = base_meta(cfg, robot)
    last = out / "checkpoints" / "last"
    start, best_score, pf = 0, _existing_best_score(out / "checkpoints" / "best"), None
    if resume:
        if not last.with_suffix(".json").is_file() or not last.with_suffix(".safetensors").is_file():
            raise PolicyFileError(f"--resume: no resumable state in {out} (need {last}.json and {last}.safetensors); "
                                  "check --out, or start a new run without --resume")
        pf = load_policy_file(last, robot=robot, n_max=cfg.n_max)
        if pf.meta.get("network") != cfg.network:
            raise PolicyFileError(f"checkpoint {last} is a {pf.meta.get('network')!r} network, the config asks for {cfg.network!r}")
        start = pf.step
        best_score = min(best_score, float(pf.meta.get("best_score", float("inf"))))
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.toml", config_to_toml(cfg))
    log_dir = out / "tb" / f"{cfg.run_name}"
    if (log_dir / "progress.csv").exists():  # SB3's CSV writer truncates: keep the earlier part of the curve
        (log_dir / "progress.csv").rename(log_dir / f"progress_until_{start:010d}_{time.time_ns()}.csv")
    model = make_model(cfg, robot, cfg.stage_at(start)[0], start, log_dir)
    cb = HarvestCallback(cfg, robot, out, meta, start_step=start, best_score=best_score, progress=progress,
                         max_wall_s=max_wall_s)
    cb.init_callback(model)
    if pf is not None:
        _resume_into(model, cfg, robot, cb, pf, max_wall_s)
        log.info("resumed %s at step %d", last, start)
    else:
        _start_fresh(model, cfg, robot, cb, max_wall_s)
    remaining = cfg.total_steps - start
    if remaining > 0:
        prev = _sigterm_as_interrupt()
        try:
            model.learn(total_timesteps=remaining, reset_num_timesteps=pf is None, callback=cb, progress_bar=False)
        except KeyboardInterrupt:
            cb.save("last", with_optimizer=True)
            cb.ledger.mark("ppo-interrupted", cb.num_timesteps)
            log.info("interrupted at step %d; checkpoint %s written, continue with --resume", cb.num_timesteps, last)
            raise
        finally:
            if prev is not None:
                signal.signal(signal.SIGTERM, prev)
    cb.save("last", with_optimizer=True)
    res = cb.run_eval()
    if not (out / "checkpoints" / "best.json").exists():
        cb.save("best", with_optimizer=False)
    cb.ledger.mark("final-eval", int(model.num_timesteps))
    return TrainResult(last, out / "checkpoints" / "best", int(model.num_timesteps), res["eval_score"], cb.best_score)


def _resume_into(model: MaskablePPO, cfg: TrainConfig, robot: Robot, cb: HarvestCallback, pf: PolicyFile,
                 max_wall_s: float | None) -> None:
    """A resumed run: the checkpoint's weights, optimizer state, step and parent; an unfinished expert phase goes on."""
    load_state_into(model.policy, pf)
    load_optimizer_state(model.policy.optimizer, pf)
    model.num_timesteps = pf.step
    if pf.meta.get("parent"):
        cb.meta = {**cb.meta, "parent": pf.meta["parent"]}
    if cfg.expert.rounds:
        _expert_phase(model, cfg, robot, cb, int(pf.meta.get("expert_round", 0)), max_wall_s)


def _start_fresh(model: MaskablePPO, cfg: TrainConfig, robot: Robot, cb: HarvestCallback,
                 max_wall_s: float | None) -> None:
    """A new run: its starting policy (``init_policy``), then expert iteration or behaviour cloning if configured."""
    if cfg.init_policy:
        cb.meta = {**cb.meta, "parent": init_from(model, cfg.init_policy, robot)}
    if cfg.expert.rounds:
        _expert_phase(model, cfg, robot, cb, 0, max_wall_s)
    elif cfg.bc.teacher:
        try:
            warm_start(model, cfg, robot, cb)
        except KeyboardInterrupt:  # recorded demonstration chunks are kept; --resume is not possible yet
            cb.ledger.mark("bc-interrupted", 0)
            raise


def _expert_phase(model: MaskablePPO, cfg: TrainConfig, robot: Robot, cb: HarvestCallback, start_round: int,
                  max_wall_s: float | None) -> None:
    """Rollout expert iteration (:mod:`harvestplan.learning.expert`), stopped resumably by Ctrl-C, SIGTERM or ``max_wall_s``.

    The signals only raise a flag, read before each episode: raised inside a numba kernel, an
    interrupt would surface as a SystemError instead of a clean stop.
    """
    from harvestplan.learning.expert import run_expert

    t0 = time.perf_counter()
    asked: list[int] = []
    prev = _signals_to_flag(asked)
    try:
        run_expert(model, cfg, robot, cb, start_round,
                   deadline=lambda: bool(asked) or (max_wall_s is not None and time.perf_counter() - t0 > max_wall_s))
        cb.best_score = float("inf")  # the rounds were chosen by validation: the final evaluation writes `best`
    except KeyboardInterrupt:
        cb.ledger.mark("expert-interrupted", 0)
        log.info("expert iteration stopped; finished chunks and rounds are kept, continue with --resume")
        raise
    finally:
        for sig, handler in prev.items():
            signal.signal(sig, handler)


def _signals_to_flag(flag: list[int]) -> dict[int, Any]:
    """Make SIGINT and SIGTERM append to ``flag`` (main thread only); returns the previous handlers."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, lambda signum, frame: flag.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)}


def _sigterm_as_interrupt() -> Any:
    """Make SIGTERM stop training like Ctrl-C (checkpoint, then exit); a background run ignores SIGINT.

    Returns the previous handler (None off the main thread, where signals cannot be set).
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def _interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, _interrupt)


def init_from(model: MaskablePPO, policy: str, robot: Robot) -> dict[str, Any]:
    """Load the weights of a policy file (``shipped``: the package's policy) into a new model.

    Returns the file's lineage (:func:`lineage`), which the new run's checkpoints carry as ``parent``.
    """
    from harvestplan.learning.policy_planner import packaged_policy_path, shipped_policy_path

    stem = shipped_policy_path() if policy == "shipped" else packaged_policy_path(policy) or Path(policy)
    pf = load_policy_file(stem, robot=robot)
    load_state_into(model.policy, pf)
    log.info("initialised from %s", stem)
    return lineage(pf.meta)


def lineage(meta: dict[str, Any]) -> dict[str, Any]:
    """What made a policy, compactly: its preset, teacher, PPO steps, expert rounds, and its own parent."""
    cfg = meta.get("config", {})
    out = {"preset": cfg.get("preset"), "teacher": cfg.get("bc", {}).get("teacher", ""), "step": int(meta.get("step", 0)),
           "expert_round": meta.get("expert_best_round", meta.get("expert_round"))}
    if meta.get("parent"):
        out["parent"] = meta["parent"]
    return out


DEMO_CHUNK = 60


def _record_chunked(robot: Robot, cfg: TrainConfig, stage: Any, folder: Path, kw: dict[str, Any]) -> Any:
    """Record the teacher in chunks of ``DEMO_CHUNK`` episodes saved under ``folder`` (a rerun reuses them)."""
    from harvestplan.learning.bc import load_demos, merge, record_teacher, save_demos

    bc = cfg.bc
    folder.mkdir(parents=True, exist_ok=True)
    parts = []
    for k, start in enumerate(range(0, bc.episodes, DEMO_CHUNK)):
        path = folder / f"part{k:03d}.npz"
        if path.exists():
            parts.append(load_demos(path))
            continue
        n = min(DEMO_CHUNK, bc.episodes - start)
        parts.append(record_teacher(robot, cfg.n_max, stage, bc.teacher, n, seed=seeds.demo_seed(cfg.seed) + k,
                                    teacher_budget_s=bc.teacher_budget_s, teacher_iterations=bc.teacher_iterations,
                                    **kw))
        save_demos(path, parts[-1])
        log.info("behaviour cloning: recorded %d/%d teacher episodes (%s)", start + n, bc.episodes, path)
    return merge(parts)


def warm_start(model: MaskablePPO, cfg: TrainConfig, robot: Robot, cb: HarvestCallback) -> None:
    """Behaviour cloning from ``cfg.bc.teacher`` (scenes like the last curriculum stage), DAgger rounds, evaluations."""
    from dataclasses import replace

    from harvestplan.learning.bc import clone, load_demos, merge, record_teacher, save_demos

    t0 = time.perf_counter()
    bc, stage = cfg.bc, cfg.stages[-1]
    kw = {"reward_scale": cfg.ppo.reward_scale}
    cache = Path(bc.demos_cache) if bc.demos_cache else None
    if cache is not None and cache.exists():
        parts = [load_demos(cache)]
        log.info("behaviour cloning: %d cached decisions from %s", len(parts[0]), cache)
    else:
        from harvestplan.planners.base import OfflinePlanner
        from harvestplan.planners.registry import get_planner

        # an offline teacher's plan cannot foresee retries: its demonstrations use static scenes
        rec_stage = replace(stage, p_two_attempts=0.0) if isinstance(get_planner(bc.teacher), OfflinePlanner) else stage
        parts = [_record_chunked(robot, cfg, rec_stage, cb.out_dir / "demos", kw)]
        cb.ledger.mark("record", 0)
        if cache is not None:
            save_demos(cache, parts[0])
    demos = parts[0]
    stats = clone(model.policy, demos, bc, seed=cfg.seed, gamma=cfg.ppo.gamma)
    _log_bc(model, cb, stats, demos, t0, 0)
    runner = PolicyRunner(model.policy, cb.meta, robot)
    rng = seeds.student_rng(cfg.seed)
    for r in range(1, bc.dagger_rounds + 1 if not parts[0].offline else 1):
        def drive(sim, public):  # noqa: ANN001, ANN202 - the student's greedy decision
            return runner.choose([sim], public.observed_m, np.zeros(1, bool), rng)[0]

        parts.append(record_teacher(robot, cfg.n_max, stage, bc.teacher, bc.dagger_episodes, seed=seeds.dagger_demo_seed(cfg.seed, r),
                                    driver=drive, **kw))
        demos = merge(parts)
        stats = clone(model.policy, demos, replace(bc, epochs=bc.dagger_epochs), seed=cfg.seed + r, gamma=cfg.ppo.gamma)
        _log_bc(model, cb, stats, demos, t0, r)
    cb.save("bc", with_optimizer=False)
    cb.ledger.mark("clone", 0)


def _log_bc(model: MaskablePPO, cb: HarvestCallback, stats: dict[str, float], demos: object, t0: float, rnd: int) -> None:
    stats = {**stats, "bc/samples": len(demos), "bc/teacher_makespan_s": demos.teacher_makespan_s,
             "bc/seconds": time.perf_counter() - t0, "bc/round": rnd}
    for k, v in stats.items():
        model.logger.record(k, v)
    res = cb.run_eval()
    model.logger.dump(rnd)
    log.info("behaviour cloning round %d: %s; eval %s", rnd, stats, res)

