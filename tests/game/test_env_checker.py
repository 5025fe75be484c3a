"""Gymnasium API conformance of MultiArmHarvestEnv."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import harvestplan.game  # noqa: F401  (registers the id)
from harvestplan.game import ENV_ID, MultiArmHarvestEnv


@pytest.mark.parametrize("extra", [False, True])
@pytest.mark.parametrize("form", ["flat", "multi"])
def test_check_env_passes(extra, form):
    """gymnasium's env checker accepts every feature set and action form."""
    env = MultiArmHarvestEnv(num_fruits=(5, 12), n_max=16, extra_features=extra, action_form=form, dynamic=True)
    check_env(env, skip_render_check=True)


def test_registered_id_makes_env():
    """The versioned id builds the env through gymnasium.make and exposes the extras."""
    env = gym.make(ENV_ID, num_fruits=8, n_max=10)
    obs, _ = env.reset(seed=1)
    assert obs.shape == env.observation_space.shape
    mask = env.unwrapped.action_masks()
    assert mask.dtype == bool and mask.any()
    assert env.get_wrapper_attr("obs_layout").n_max == 10


def test_observation_within_space_along_episode(env25):
    """Every observation of an episode lies in the observation space."""
    rng = np.random.default_rng(0)
    obs, _ = env25.reset(seed=3)
    done = False
    while not done:
        assert env25.observation_space.contains(obs)
        valid = np.flatnonzero(env25.action_masks())
        obs, _, term, trunc, _ = env25.step(int(rng.choice(valid)))
        done = term or trunc
    assert env25.observation_space.contains(obs)
