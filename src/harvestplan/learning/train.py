"""Training: optional behaviour cloning, then MaskablePPO through the curriculum, with resume.

    harvestplan train --preset cpu --out runs/cpu            # or --config my.toml (the one entry point)
    harvestplan train --preset cpu --out runs/cpu --resume   # after an interruption (Ctrl-C or SIGTERM)

Reads top to bottom (the callback is in :mod:`harvestplan.learning.train_callback`): build the env copies and the model, restore ``checkpoints/last`` when
resuming (the step count continues) or clone the teacher when asked, then learn. A callback
switches curriculum stages, logs to TensorBoard (``charts/``: every reward term per episode,
makespan, remaining fruits, episode length, return, held-out evaluations, steps/s;
``losses/``: PPO's losses, KL, clip fraction, entropy; ``bc/``: the cloning phase), shows a
progress bar, evaluates on held-out seeded scenes (``eval.csv`` too), and writes checkpoints
atomically: ``last`` (with the optimizer, for resuming) and ``best`` (best evaluation).
"""

from __future__ import annotations

import json
import logging
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from sb3_contrib import MaskablePPO
from stable_baselines3.common.logger import CSVOutputFormat, Logger
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from harvestplan import seeds
from harvestplan.errors import PolicyFileError
from harvestplan.learning.config import StageConfig, TrainConfig, config_to_toml
from harvestplan.learning.curriculum import LearningEnv
from harvestplan.learning.extractors import policy_spec
from harvestplan.learning.policy_io import (
    PolicyFile,
    load_optimizer_state,
    load_policy_file,
    load_state_into,
)
from harvestplan.learning.policy_planner import PolicyRunner
from harvestplan.learning.train_callback import HarvestCallback, RenameTags, base_meta
from harvestplan.robot.description import Robot
from harvestplan.robot.io import load_robot
from harvestplan.util.files import atomic_write_text

if TYPE_CHECKING:
    import gymnasium as gym

    from harvestplan.learning.bc import Demonstrations

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainResult:
    """What a run produced: checkpoint stems, final step count, last and best evaluation scores."""

    last: Path
    best: Path
    steps: int
    last_score: float
    best_score: float


def _env_maker(cfg: TrainConfig, robot: Robot, stage: StageConfig, seed: int) -> Callable[[], gym.Env]:
    """Makes one vectorised copy of :class:`LearningEnv` (its own scene stream ``seed``)."""
    def make() -> gym.Env:
        return LearningEnv(robot, cfg.n_max, stage, seed=seed, layout_seed=cfg.seed,
                           reward_scale=cfg.ppo.reward_scale, observation=cfg.observation)
    return make


def make_model(cfg: TrainConfig, robot: Robot, stage_idx: int, env_seed: int, log_dir: Path | None) -> MaskablePPO:
    """MaskablePPO over ``cfg.ppo.n_envs`` copies of :class:`LearningEnv`."""
    stage = cfg.stages[stage_idx]
    fns = [_env_maker(cfg, robot, stage, seeds.env_copy_seed(env_seed, i)) for i in range(cfg.ppo.n_envs)]
    venv = SubprocVecEnv(fns) if cfg.vec_env == "subproc" else DummyVecEnv(fns)
    cls, kw = policy_spec(cfg.network, base_meta(cfg, robot)["layout"], cfg.net.__dict__)
    p = cfg.ppo
    model = MaskablePPO(cls, venv, policy_kwargs=kw, learning_rate=p.learning_rate, gamma=p.gamma, n_steps=p.n_steps,
                        batch_size=p.batch_size, n_epochs=p.n_epochs, gae_lambda=p.gae_lambda, clip_range=p.clip_range,
                        ent_coef=p.ent_coef, vf_coef=p.vf_coef, max_grad_norm=p.max_grad_norm,
                        target_kl=p.target_kl or None, clip_range_vf=p.clip_range_vf or None,
                        seed=seeds.ppo_seed(cfg.seed, env_seed), device=cfg.device, verbose=0)
    if log_dir is not None:
        model.set_logger(Logger(str(log_dir), [RenameTags(str(log_dir)), CSVOutputFormat(str(log_dir / "progress.csv"))]))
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
    from harvestplan.learning.policy_files import packaged_policy_path, shipped_policy_path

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


def _record_chunked(robot: Robot, cfg: TrainConfig, stage: StageConfig, folder: Path, reward_scale: float) -> Demonstrations:
    """Record the teacher in chunks of ``DEMO_CHUNK`` episodes saved under ``folder`` (a rerun reuses them)."""
    from harvestplan.learning.bc import load_demos, merge, record_teacher, save_demos

    bc = cfg.bc
    folder.mkdir(parents=True, exist_ok=True)
    parts: list[Demonstrations] = []
    for k, start in enumerate(range(0, bc.episodes, DEMO_CHUNK)):
        path = folder / f"part{k:03d}.npz"
        if path.exists():
            parts.append(load_demos(path))
            continue
        n = min(DEMO_CHUNK, bc.episodes - start)
        parts.append(record_teacher(robot, cfg.n_max, stage, bc.teacher, n, seed=seeds.demo_seed(cfg.seed) + k,
                                    teacher_budget_s=bc.teacher_budget_s, teacher_iterations=bc.teacher_iterations,
                                    reward_scale=reward_scale))
        save_demos(path, parts[-1])
        log.info("behaviour cloning: recorded %d/%d teacher episodes (%s)", start + n, bc.episodes, path)
    return merge(parts)


def warm_start(model: MaskablePPO, cfg: TrainConfig, robot: Robot, cb: HarvestCallback) -> None:
    """Behaviour cloning from ``cfg.bc.teacher`` (scenes like the last curriculum stage), DAgger rounds, evaluations."""
    from dataclasses import replace

    from harvestplan.learning.bc import clone, load_demos, merge, record_teacher, save_demos

    t0 = time.perf_counter()
    bc, stage = cfg.bc, cfg.stages[-1]
    scale = cfg.ppo.reward_scale
    cache = Path(bc.demos_cache) if bc.demos_cache else None
    if cache is not None and cache.exists():
        parts = [load_demos(cache)]
        log.info("behaviour cloning: %d cached decisions from %s", len(parts[0]), cache)
    else:
        from harvestplan.planners.base import OfflinePlanner
        from harvestplan.planners.registry import get_planner

        # an offline teacher's plan cannot foresee retries: its demonstrations use static scenes
        rec_stage = replace(stage, p_two_attempts=0.0) if isinstance(get_planner(bc.teacher), OfflinePlanner) else stage
        parts = [_record_chunked(robot, cfg, rec_stage, cb.out_dir / "demos", scale)]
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
                                    driver=drive, reward_scale=scale))
        demos = merge(parts)
        stats = clone(model.policy, demos, replace(bc, epochs=bc.dagger_epochs), seed=cfg.seed + r, gamma=cfg.ppo.gamma)
        _log_bc(model, cb, stats, demos, t0, r)
    cb.save("bc", with_optimizer=False)
    cb.ledger.mark("clone", 0)


def _log_bc(model: MaskablePPO, cb: HarvestCallback, stats: dict[str, float], demos: Demonstrations, t0: float, rnd: int) -> None:
    stats = {**stats, "bc/samples": len(demos), "bc/teacher_makespan_s": demos.teacher_makespan_s,
             "bc/seconds": time.perf_counter() - t0, "bc/round": rnd}
    for k, v in stats.items():
        model.logger.record(k, v)
    res = cb.run_eval()
    model.logger.dump(rnd)
    log.info("behaviour cloning round %d: %s; eval %s", rnd, stats, res)

