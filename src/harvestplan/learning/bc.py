"""Behaviour-cloning warm start: imitate a planner's decisions before PPO (optional, ``[bc]``).

The teacher (any registered online planner, ``greedy`` by default) drives
:class:`harvestplan.learning.curriculum.LearningEnv` for some episodes; every decision gives
one sample ``(obs [D], joint mask [n_max*M], action, reward)``; the value targets are the
returns of the env's own (scaled) reward under the PPO discount. The policy is then trained with

    loss = -log pi(teacher action | obs, mask) + value_coef * (V(obs) - return)^2

so PPO starts from the teacher's behaviour with a critic that already fits it. Measured
against pure PPO in docs/learning.md.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch as th

from harvestplan import seeds
from harvestplan.learning.config import BCConfig, StageConfig
from harvestplan.learning.curriculum import LearningEnv
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator

if TYPE_CHECKING:
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Demonstrations:
    """Recorded teacher decisions.

    Shapes: ``obs [N, D]``, ``masks [N, n_max*M]``, ``actions [N]``, ``rewards [N]`` (the
    env's reward times the reward scale), ``episodes [N]`` (episode index of each sample).
    """

    obs: np.ndarray
    masks: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    episodes: np.ndarray
    teacher_makespan_s: float
    offline: bool = False

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    def returns(self, gamma: float) -> np.ndarray:
        """Discounted return from each sample to the end of its episode, ``[N]`` float32."""
        out = np.empty(len(self), dtype=np.float64)
        acc, last = 0.0, None
        for i in range(len(self) - 1, -1, -1):
            if self.episodes[i] != last:
                acc, last = 0.0, self.episodes[i]
            acc = float(self.rewards[i]) + gamma * acc
            out[i] = acc
        return out.astype(np.float32)


def record_teacher(robot: Robot, n_max: int, stage: StageConfig, teacher: str, episodes: int, *, seed: int,
                   reward_scale: float = 1.0, driver: Callable[[Simulator, Scene], tuple[int, int]] | None = None,
                   teacher_budget_s: float | None = None, teacher_iterations: int = 0) -> Demonstrations:
    """Run ``teacher`` for ``episodes`` scenes of ``stage`` and record its decisions and the (scaled) rewards.

    Args:
        teacher: Registry name. An online planner labels every visited state; an offline
            planner (``lns``, ``best``) plans each scene once and its plan is replayed
            (the queue rule of :func:`harvestplan.sim.plan.execute_plan`; where the plan has
            nothing available for the waiting group, ``greedy`` decides).
        driver: When given (DAgger), this policy chooses the actions that are executed,
            while the teacher (online only) still gives the labels.
        teacher_budget_s: Planning time per scene for an offline teacher (wall clock).
        teacher_iterations: When > 0, an offline teacher stops after this many iterations of
            its stopping rule instead (deterministic: the same demonstrations under any load).
    """
    from harvestplan.planners.base import OfflinePlanner, OnlinePlanner
    from harvestplan.planners.registry import get_planner
    from harvestplan.planners.stop import MaxIterations, MaxRuntime

    planner = get_planner(teacher)
    offline = isinstance(planner, OfflinePlanner)
    fallback = get_planner("greedy") if offline else planner
    if not isinstance(fallback, OnlinePlanner):
        raise ValueError(f"teacher {teacher!r} is neither an offline nor an online planner")
    env = LearningEnv(robot, n_max, stage, seed=seed, layout_seed=seed, reward_scale=reward_scale)
    M = robot.max_arms_per_group
    rng = seeds.teacher_rng(seed)
    obs_l, mask_l, act_l, rew_l, ep_l, spans = [], [], [], [], [], []
    for ep in range(episodes):
        obs, _ = env.reset()
        base = env.game
        public = base.scene.public()
        fallback.begin(robot, public, rng)
        stop = (MaxIterations(teacher_iterations) if teacher_iterations > 0
                else None if teacher_budget_s is None else MaxRuntime(teacher_budget_s))
        queues = [list(q) for q in planner.plan(robot, public, rng, stop)[0].queues] \
            if isinstance(planner, OfflinePlanner) else None
        done = False
        while not done:
            sim = base.simulator
            mask = env.action_masks().copy()
            f, a = _from_plan(queues, sim, mask, M) if queues is not None else (-1, -1)
            if f < 0:
                f, a = fallback.decide(sim, public, rng)
            label = int(f) * M + int(a)
            if not mask[label]:
                raise RuntimeError(f"teacher {teacher!r} chose an unavailable decision ({f}, {a})")
            obs_l.append(obs)
            mask_l.append(mask)
            act_l.append(label)
            action = label if driver is None else int(np.dot(driver(sim, public), (M, 1)))
            obs, r, term, trunc, info = env.step(action)
            rew_l.append(float(r))
            ep_l.append(ep)
            done = term or trunc
        spans.append(info["makespan_s"])
    return Demonstrations(np.asarray(obs_l, np.float32), np.asarray(mask_l, bool), np.asarray(act_l, np.int64),
                          np.asarray(rew_l, np.float32), np.asarray(ep_l, np.int64), float(np.mean(spans)), offline)


def save_demos(path: Path, demos: Demonstrations) -> None:
    """Write demonstrations as a compressed ``.npz`` of plain arrays (read back without pickle)."""
    import io

    from harvestplan.util.files import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, obs=demos.obs, masks=demos.masks, actions=demos.actions, rewards=demos.rewards,
                        episodes=demos.episodes, span=np.float64(demos.teacher_makespan_s),
                        offline=np.bool_(demos.offline))
    atomic_write_bytes(Path(path), buf.getvalue())


def load_demos(path: Path) -> Demonstrations:
    """Read :func:`save_demos` output (``allow_pickle=False``)."""
    with np.load(Path(path), allow_pickle=False) as z:
        return Demonstrations(z["obs"], z["masks"], z["actions"], z["rewards"], z["episodes"], float(z["span"]),
                              bool(z["offline"]))


def _from_plan(queues: list[list[tuple[int, int]]], sim: Simulator, mask: np.ndarray, M: int) -> tuple[int, int]:
    """Next entry of the waiting group's queue that is available now, as (fruit, arm_local); (-1, -1) if none."""
    g = sim.deciding_group
    lo = int(sim.grp_off[g])
    q = queues[g]
    while q:
        f, arm = q.pop(0)
        if mask[f * M + arm - lo]:
            return f, arm - lo
    return -1, -1


def merge(parts: list[Demonstrations]) -> Demonstrations:
    """Concatenate recorded demonstrations (DAgger aggregation); episode indices stay distinct."""
    eps, off = [], 0
    for p in parts:
        eps.append(p.episodes + off)
        off += int(p.episodes.max()) + 1 if len(p) else 0
    return Demonstrations(np.concatenate([p.obs for p in parts]), np.concatenate([p.masks for p in parts]),
                          np.concatenate([p.actions for p in parts]), np.concatenate([p.rewards for p in parts]),
                          np.concatenate(eps),
                          float(np.mean([p.teacher_makespan_s for p in parts])), any(p.offline for p in parts))


def _forward(policy: MaskableActorCriticPolicy, obs: th.Tensor, masks: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """One pass: values ``[B, 1]`` and masked logits ``[B, n_max*M]`` (invalid actions at -1e8)."""
    features = policy.extract_features(obs)
    assert isinstance(features, th.Tensor), "the learned planners' policies share one features extractor"
    latent_pi, latent_vf = policy.mlp_extractor(features)
    logits = policy.action_net(latent_pi)
    return policy.value_net(latent_vf), th.where(masks, logits, th.full_like(logits, -1e8))


def clone(policy: MaskableActorCriticPolicy, demos: Demonstrations, cfg: BCConfig, *, seed: int, gamma: float) -> dict[str, float]:
    """Train ``policy`` (an SB3 MaskableActorCriticPolicy) on ``demos``; returns final metrics.

    Uses its own Adam (``cfg.learning_rate``); PPO's optimizer is untouched.
    """
    gen = th.Generator().manual_seed(seed)
    opt = th.optim.Adam(policy.parameters(), lr=cfg.learning_rate)
    obs = th.as_tensor(demos.obs)
    masks = th.as_tensor(demos.masks)
    acts = th.as_tensor(demos.actions)
    rets = th.as_tensor(demos.returns(gamma))
    n = len(demos)
    policy.set_training_mode(True)
    stats: dict[str, float] = {}
    for epoch in range(cfg.epochs):
        perm = th.randperm(n, generator=gen)
        tot_nll = tot_v = tot_acc = 0.0
        for i in range(0, n, cfg.batch_size):
            idx = perm[i:i + cfg.batch_size]
            values, logits = _forward(policy, obs[idx], masks[idx])
            log_prob = th.log_softmax(logits, dim=1).gather(1, acts[idx, None]).squeeze(1)
            nll = -log_prob.mean()
            v_loss = th.nn.functional.mse_loss(values.flatten(), rets[idx])
            loss = nll + cfg.value_coef * v_loss
            opt.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
            opt.step()
            pred = logits.detach().argmax(dim=1)
            k = len(idx)
            tot_nll += float(nll.detach()) * k
            tot_v += float(v_loss.detach()) * k
            tot_acc += float((pred == acts[idx]).float().sum())
        stats = {"bc/nll": tot_nll / n, "bc/value_mse": tot_v / n, "bc/accuracy": tot_acc / n, "bc/epoch": epoch + 1}
        log.info("bc epoch %d: nll %.3f, value mse %.2f, accuracy %.3f", epoch + 1, stats["bc/nll"],
                 stats["bc/value_mse"], stats["bc/accuracy"])
    policy.set_training_mode(False)
    return stats
