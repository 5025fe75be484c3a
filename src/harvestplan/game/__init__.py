"""The Markov game of Sec. 3.2: states, actions, rewards, and the environments built on them.

* :class:`MultiArmHarvestEnv` (Gymnasium, id ``harvestplan/MultiArmHarvest-v0``): one
  centralized decision per step for the waiting group (CTCE), ``action_masks()`` for
  sb3-contrib's MaskablePPO.
* :class:`HarvestAECEnv` (PettingZoo AEC, in :mod:`harvestplan.game.pettingzoo_env`): one
  agent per group of arms.

Importing this package registers the Gymnasium id.
"""

from __future__ import annotations

import gymnasium

from harvestplan.game.actions import ACTION_FORMS, ActionCodec
from harvestplan.game.env import MultiArmHarvestEnv
from harvestplan.game.observation import ObservationBuilder, ObsLayout, reference_time_s
from harvestplan.game.reward import RewardConfig, step_reward
from harvestplan.game.scene_source import SceneSource

ENV_ID = "harvestplan/MultiArmHarvest-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="harvestplan.game.env:MultiArmHarvestEnv")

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
