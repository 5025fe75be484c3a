"""The Markov game of Sec. 3.2 as a PettingZoo AEC environment: one agent per group of arms."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from harvestplan.errors import InvalidDecisionError
from harvestplan.game.env import MultiArmHarvestEnv

_TERMINAL_TERMS = ("r_harvested", "r_truncation")


class GroupAgents:
    """What the AEC and the parallel env share: the game, one agent per robot group, their spaces."""

    def _init_game(self, kwargs: dict[str, Any]) -> None:
        """Build the flat-action game from ``kwargs`` (``action_form`` is ignored) and the agents' spaces."""
        kwargs.pop("action_form", None)
        self.game = MultiArmHarvestEnv(action_form="flat", **kwargs)
        self.render_mode = None
        self.possible_agents = [g.name for g in self.game.robot.groups]
        size = self.game.action_codec.joint_size
        obs_space = spaces.Dict({
            "observation": self.game.observation_space,
            "action_mask": spaces.Box(0, 1, (size,), dtype=np.int8),
        })
        # one observation space object, shared; one action space per agent, seeded apart
        self.observation_spaces = dict.fromkeys(self.possible_agents, obs_space)
        self.action_spaces = {a: spaces.Discrete(size) for a in self.possible_agents}
        self._zero_mask = np.zeros(size, dtype=np.int8)

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]


def terminal_reward(info: dict[str, Any]) -> float:
    """The part of a step's reward that goes to every agent (+100 all harvested, -50 at ``k_max``)."""
    return float(sum(info[t] for t in _TERMINAL_TERMS))


class HarvestAECEnv(GroupAgents, AECEnv):
    """Multi-arm fruit picking as an agent-environment-cycle game (Sec. 3.2, Algorithm 1).

    ## Description

    Each group of arms (the paper's two agents, Group-U and Group-D; more on larger robots)
    is an agent named after its group in the robot description. ``agent_selection`` is
    always the group that waits for a decision; a group that the simulator makes wait
    twice in a row is selected twice in a row. The dynamics, rewards and options are those
    of :class:`harvestplan.game.env.MultiArmHarvestEnv` (which this class drives), so the
    two environments cannot disagree.

    ## Action Space

    Per agent ``Discrete(n_max * M)``: ``action = fruit * M + arm_local`` (``arm_local`` =
    index of the arm within the agent's group). An unavailable action is a pass.

    ## Observation Space

    Per agent ``Dict(observation=Box, action_mask=Box(0, 1, (n_max * M,), int8))``. The
    observation is the centralized state S_k of :mod:`harvestplan.game.observation`
    (identical for every agent; its last ``G`` entries say who decides). ``action_mask``
    marks the available actions for the selected agent and is all zero for the others.

    ## Rewards

    The deciding agent receives its decision's reward (time, exploration, conflict, pass);
    the terminal terms (+100 every target harvested, -50 at ``k_max``) go to every agent.

    ## Episode End

    All agents terminate together when no group can take another assignment, or are
    truncated together at ``k_max`` steps.

    ## Arguments

    Keyword arguments are those of :class:`MultiArmHarvestEnv`, except ``action_form``
    (always flat here).

    ## Version History

    * v0: first version.
    """

    metadata = {"name": "harvestplan_multiarm_v0", "render_modes": [], "is_parallelizable": False}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__()
        self._init_game(kwargs)
        self._index = {name: i for i, name in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        self._state, info = self.game.reset(seed=seed, options=options)
        self._mask = info["action_mask"]
        self.agents = self.possible_agents[:]
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos: dict[str, dict[str, Any]] = {a: {} for a in self.agents}
        self.agent_selection = self.possible_agents[self.game.simulator.deciding_group]

    def observe(self, agent: str) -> dict[str, np.ndarray]:
        mask = self._mask if agent == self.agent_selection and not self._episode_over() else self._zero_mask
        return {"observation": self._state.copy(), "action_mask": mask.copy()}

    def _episode_over(self) -> bool:
        return any(self.terminations.values()) or any(self.truncations.values())

    def step(self, action: int | None) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        if action is None:
            raise InvalidDecisionError(f"{agent!r} is live: step it with an action, not None")
        self._cumulative_rewards[agent] = 0.0
        self._state, reward, terminated, truncated, info = self.game.step(int(action))
        self._mask = info["action_mask"]
        self.rewards = dict.fromkeys(self.agents, terminal_reward(info))
        self.rewards[agent] = reward
        self.infos = {a: {} for a in self.agents}
        self.infos[agent] = {k: v for k, v in info.items() if k != "action_mask"}
        if terminated or truncated:
            self.terminations = dict.fromkeys(self.agents, bool(terminated))
            self.truncations = dict.fromkeys(self.agents, bool(truncated and not terminated))
        else:
            self.agent_selection = self.possible_agents[self.game.simulator.deciding_group]
        self._accumulate_rewards()

    def render(self) -> None:
        """No rendering (plots of a run live in :mod:`harvestplan.plotting`)."""
        return None

    def close(self) -> None:
        """Nothing to release."""
        return None
