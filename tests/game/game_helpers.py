"""Helpers of the Markov game tests: a random masked policy and a random episode.

A module of its own, not ``conftest.py``: tests import it by a name no other test folder uses,
so any subset of the test folders collects together (two ``conftest`` modules cannot both be
imported as ``conftest``).
"""

from __future__ import annotations

import numpy as np

from harvestplan.game import MultiArmHarvestEnv


def masked_random_action(env: MultiArmHarvestEnv, rng: np.random.Generator) -> int:
    """A uniformly random available flat action."""
    valid = np.flatnonzero(env.joint_action_masks())
    return int(valid[rng.integers(len(valid))])


def run_random_episode(env: MultiArmHarvestEnv, seed: int, policy_seed: int = 0) -> tuple[list, dict]:
    """Play one episode with a random masked policy; returns the per-step records and the last info."""
    rng = np.random.default_rng(policy_seed)
    obs, info = env.reset(seed=seed)
    records = [(obs, 0.0, False, False)]
    done = False
    while not done:
        a = masked_random_action(env, rng)
        obs, r, term, trunc, info = env.step(a)
        records.append((obs, r, term, trunc, a))
        done = term or trunc
    return records, info
