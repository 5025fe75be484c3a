"""Gymnasium registration of the Markov game, without importing the game itself.

``import harvestplan`` calls :func:`register_envs`, so after it::

    import gymnasium as gym
    env = gym.make("harvestplan/MultiArmHarvest-v0", num_fruits=25)

works (the env module, numba kernels included, load on the first ``gym.make``). Only
``gymnasium`` is imported here; nothing of torch or Stable-Baselines3. Without gymnasium
installed this is a no-op.
"""

from __future__ import annotations

import importlib.util

ENV_ID = "harvestplan/MultiArmHarvest-v0"
ENTRY_POINT = "harvestplan.game.env:MultiArmHarvestEnv"
# the paper's k_max (harvestplan.sim.simulator.K_MAX; tests/game/test_registration.py checks they
# agree): the env truncates there itself, and gymnasium's TimeLimit wrapper says so in the spec
MAX_EPISODE_STEPS = 2000


def register_envs() -> bool:
    """Register :data:`ENV_ID` with gymnasium once; returns False when gymnasium is not installed."""
    if importlib.util.find_spec("gymnasium") is None:
        return False
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT, max_episode_steps=MAX_EPISODE_STEPS)
    return True
