"""What a training run watches: held-out evaluations, episode metrics, TensorBoard tags and checkpoints.

:class:`HarvestCallback` is the one SB3 callback of :func:`harvestplan.learning.train.train`: it
switches curriculum stages, logs every reward term per episode, evaluates on held-out seeded
scenes (``eval.csv``), writes ``last`` and ``best`` checkpoints atomically, shows a progress bar
and stops at a wall-clock limit when one is given.
"""

from __future__ import annotations

import csv
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, TensorBoardOutputFormat

from harvestplan.game.reward import TERM_NAMES
from harvestplan.learning.config import TrainConfig
from harvestplan.learning.curriculum import held_out_scenes
from harvestplan.learning.features import FeatureLayout
from harvestplan.learning.ledger import CpuLedger
from harvestplan.learning.policy_io import robot_hash, save_policy
from harvestplan.learning.policy_planner import PolicyRunner, PPOPlanner
from harvestplan.planners.base import run_online
from harvestplan.robot.description import Robot

log = logging.getLogger(__name__)
REMAINING_PENALTY_S = 30.0  # evaluation score = mean makespan + this * mean remaining fruits


class RenameTags(KVWriter):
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
        policy = self.model.policy
        if not isinstance(policy, MaskableActorCriticPolicy):
            raise TypeError(f"training evaluates a MaskableActorCriticPolicy, not {type(policy).__name__}")
        res = evaluate(PolicyRunner(policy, self.meta, self.robot), self.robot, self.cfg)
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

