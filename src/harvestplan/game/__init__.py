"""The Markov game of Sec. 3.2: states, actions, rewards, and the environments built on them.

* :class:`MultiArmHarvestEnv` (Gymnasium, id ``harvestplan/MultiArmHarvest-v0``): one
  centralized decision per step for the waiting group (CTCE), ``action_masks()`` for
  sb3-contrib's MaskablePPO.
* PettingZoo, one agent per group of arms, in the conventional layout
  :mod:`harvestplan.game.multiarm_harvest_v0` (``env()``, ``raw_env()``, ``parallel_env()``):
  :class:`HarvestAECEnv` (AEC) and :class:`HarvestParallelEnv` (parallel API, turn-based).

``import harvestplan`` registers the Gymnasium id (:mod:`harvestplan.envs`).
"""

from __future__ import annotations

from harvestplan.envs import ENV_ID, register_envs
from harvestplan.game.actions import ACTION_FORMS, ActionCodec
from harvestplan.game.env import MultiArmHarvestEnv
from harvestplan.game.observation import ObservationBuilder, ObsLayout, reference_time_s
from harvestplan.game.reward import RewardConfig, step_reward
from harvestplan.game.scene_source import SceneSource

register_envs()  # also done by ``import harvestplan`` (harvestplan.envs)

__all__ = [
    "ACTION_FORMS",
    "ENV_ID",
    "ActionCodec",
    "MultiArmHarvestEnv",
    "ObsLayout",
    "ObservationBuilder",
    "RewardConfig",
    "SceneSource",
    "reference_time_s",
    "step_reward",
]
