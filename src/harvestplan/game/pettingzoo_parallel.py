"""The Markov game of Sec. 3.2 in PettingZoo's parallel API: a turn-based game, one agent per group."""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import ParallelEnv

from harvestplan.errors import InvalidDecisionError
from harvestplan.game.pettingzoo_env import GroupAgents, terminal_reward


class HarvestParallelEnv(GroupAgents, ParallelEnv):
    """Multi-arm fruit picking with every agent stepping at once (Sec. 3.2, Algorithm 1).

    ## Description

    The same game as :class:`harvestplan.game.pettingzoo_env.HarvestAECEnv` (agents named after
    the robot's groups, dynamics of :class:`MultiArmHarvestEnv`), through
    :class:`pettingzoo.ParallelEnv`. The game is turn-based: at every step exactly one agent,
    the group the simulator makes wait for a decision, has a non-zero ``action_mask``; its
    action is applied and the other agents' actions are ignored (they are busy).

    ## Action Space / Observation Space

    As in the AEC env: ``Discrete(n_max * M)`` per agent, and
    ``Dict(observation=Box, action_mask=Box(0, 1, (n_max * M,), int8))``.

    ## Rewards

    The acting agent gets its decision's reward; the terminal terms go to every agent.

    ## Episode End

    Every agent terminates (or is truncated at ``k_max``) at the same step; ``agents`` is then empty.

    ## Arguments

    Keyword arguments of :class:`MultiArmHarvestEnv`, except ``action_form`` (always flat).

    ## Version History

    * v0: first version.
    """

    metadata = {"name": "harvestplan_multiarm_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, **kwargs: Any) -> None:
        self._init_game(kwargs)
        self.agents: list[str] = []

    @property
    def acting_agent(self) -> str:
        """The agent whose action the next :meth:`step` applies (the simulator's deciding group)."""
        return self.possible_agents[self.game.simulator.deciding_group]

    def _observations(self, agents: list[str], over: bool) -> dict[str, dict[str, np.ndarray]]:
        acting = None if over else self.acting_agent
        return {a: {"observation": self._state.copy(),
                    "action_mask": (self._mask if a == acting else self._zero_mask).copy()} for a in agents}

    def reset(self, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
        self._state, info = self.game.reset(seed=seed, options=options)
        self._mask = info["action_mask"]
        self.agents = self.possible_agents[:]
        return self._observations(self.agents, False), {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, Any], dict[str, float], dict[str, bool],
                                                     dict[str, bool], dict[str, dict[str, Any]]]:
        """Apply the acting agent's action; the others' are ignored."""
        if not self.agents:
            raise InvalidDecisionError("the episode is over (or never started); call reset() first")
        live = self.agents[:]
        acting = self.acting_agent
        if actions.get(acting) is None:
            raise InvalidDecisionError(f"no action for {acting!r}, the agent whose turn it is (see acting_agent)")
        self._state, reward, terminated, truncated, info = self.game.step(int(actions[acting]))
        self._mask = info["action_mask"]
        over = bool(terminated or truncated)
        rewards = dict.fromkeys(live, terminal_reward(info))
        rewards[acting] = float(reward)
        infos: dict[str, dict[str, Any]] = {a: {} for a in live}
        infos[acting] = {k: v for k, v in info.items() if k != "action_mask"}
        terms = dict.fromkeys(live, bool(terminated))
        truncs = dict.fromkeys(live, bool(truncated and not terminated))
        obs = self._observations(live, over)
        if over:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> None:
        """No rendering (plots of a run live in :mod:`harvestplan.plotting`)."""
        return None

    def close(self) -> None:
        """Nothing to release."""
        return None
