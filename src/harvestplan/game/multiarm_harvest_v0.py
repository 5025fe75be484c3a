"""PettingZoo's conventional entry points for the Markov game (like ``pettingzoo.butterfly.pistonball_v6``)::

    from harvestplan.game import multiarm_harvest_v0

    env = multiarm_harvest_v0.env(num_fruits=25)               # AEC, with PettingZoo's safety wrappers
    raw = multiarm_harvest_v0.raw_env(num_fruits=25)           # AEC, unwrapped
    par = multiarm_harvest_v0.parallel_env(num_fruits=25)      # parallel API (turn-based)

Keyword arguments are those of :class:`harvestplan.game.env.MultiArmHarvestEnv`.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils import wrappers
from pettingzoo.utils.env import AECEnv

from harvestplan.game.pettingzoo_env import HarvestAECEnv
from harvestplan.game.pettingzoo_parallel import HarvestParallelEnv

__all__ = ["env", "parallel_env", "raw_env"]


def raw_env(**kwargs: Any) -> HarvestAECEnv:
    """The AEC env without wrappers."""
    return HarvestAECEnv(**kwargs)


def env(**kwargs: Any) -> AECEnv:
    """The AEC env wrapped as PettingZoo recommends (out-of-bounds actions and call order asserted)."""
    wrapped: AECEnv = wrappers.AssertOutOfBoundsWrapper(raw_env(**kwargs))
    return wrappers.OrderEnforcingWrapper(wrapped)


def parallel_env(**kwargs: Any) -> HarvestParallelEnv:
    """The parallel-API env (:class:`HarvestParallelEnv`)."""
    return HarvestParallelEnv(**kwargs)
