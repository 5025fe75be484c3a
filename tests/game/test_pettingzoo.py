"""PettingZoo AEC conformance of HarvestAECEnv."""

from __future__ import annotations

import numpy as np
from pettingzoo.test import api_test

from harvestplan.game.pettingzoo_env import HarvestAECEnv
from harvestplan.robot.io import load_robot


def test_api_test_passes():
    """pettingzoo's api_test accepts the AEC env on the paper robot."""
    api_test(HarvestAECEnv(num_fruits=10, n_max=12), num_cycles=200)


def test_api_test_passes_three_groups():
    """The AEC env generalises to a robot with more groups (agents named after them)."""
    robot = load_robot("apple12")
    env = HarvestAECEnv(robot=robot, num_fruits=12, n_max=14, extra_features=True)
    api_test(env, num_cycles=200)
    assert env.possible_agents == [g.name for g in robot.groups]


def test_selected_agent_is_waiting_group_and_mask_is_its_own():
    """agent_selection is the simulator's deciding group and only it gets a non-zero mask."""
    env = HarvestAECEnv(num_fruits=10, n_max=12)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for agent in env.agent_iter(200):
        obs, _, term, trunc, _ = env.last()
        if term or trunc:
            env.step(None)
            continue
        sim = env.game.simulator
        assert agent == env.possible_agents[sim.deciding_group]
        others = [a for a in env.agents if a != agent]
        assert all(not env.observe(a)["action_mask"].any() for a in others)
        env.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
