"""Policies that read the game env's own state S_k (the paper's, Sec. 3.2.1): layout and evaluation.

``observation = "game"`` in a training config (the ``paper-method`` preset) trains the Fig. 4
network on :class:`harvestplan.game.MultiArmHarvestEnv`'s faithful observation instead of
:mod:`harvestplan.learning.features`. Such a policy is evaluated by running the env itself:
the env keeps the state the observation needs (each group's previous target, its arm and
its operational time), and the simulator behind it is the one every planner is timed with.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th

from harvestplan.game.env import MultiArmHarvestEnv
from harvestplan.game.observation import ObsLayout as GameLayout
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene


def game_layout_dict(robot: Robot, n_max: int) -> dict[str, Any]:
    """The policy-file ``layout`` of a game-observation policy (``build_policy`` reads the sizes)."""
    lay = GameLayout.for_robot(robot, n_max, False)
    return {"source": "game", "n_max": lay.n_max, "num_groups": lay.num_groups, "num_arms": lay.num_arms,
            "max_arms": lay.max_arms_per_group, "fruit_feat": lay.fruit_feat,
            "global_feat": lay.group_size + lay.num_groups}


def run_episode(policy: th.nn.Module, robot: Robot, scene: Scene, n_max: int, *,
                env: MultiArmHarvestEnv | None = None, deterministic: bool = True,
                rng: np.random.Generator | None = None) -> dict[str, Any]:
    """One episode of ``scene`` in the game env, the policy deciding; returns ``info["metrics"]``.

    Args:
        policy: An SB3 maskable policy over the game observation.
        robot: Robot description.
        scene: The (true) scene; the env shows the policy its observed positions.
        n_max: The policy's fruit capacity.
        env: An env to reuse (made when ``None``).
        deterministic: Argmax decoding when True, sampling from the policy otherwise.
        rng: Seeds torch's sampler when ``deterministic`` is False.
    """
    env = env or MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max))
    if rng is not None:
        th.manual_seed(int(rng.integers(2**31)))
    obs, _ = env.reset(options={"scene": scene})
    policy.set_training_mode(False)
    while True:
        with th.inference_mode():
            act, _ = policy.predict(obs, deterministic=deterministic, action_masks=env.action_masks())
        obs, _, term, trunc, info = env.step(int(act))
        if term or trunc:
            return info["metrics"]


def evaluate_game(policy: th.nn.Module, robot: Robot, scenes: dict[str, list[Scene]], n_max: int) -> dict[str, float]:
    """Mean makespan and remaining fruits per scene set (greedy decoding), keys ``eval_<set>_...``."""
    env = MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max))
    out: dict[str, float] = {}
    for tag, group in scenes.items():
        res = [run_episode(policy, robot, sc, n_max, env=env) for sc in group]
        out[f"eval_{tag}_makespan_s"] = float(np.mean([r["makespan_s"] for r in res]))
        out[f"eval_{tag}_remaining"] = float(np.mean([r["remaining"] for r in res]))
    return out
