"""Fixtures of the Markov game tests: small environments and a random masked policy."""

from __future__ import annotations

import numpy as np
import pytest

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


@pytest.fixture()
def env25() -> MultiArmHarvestEnv:
    """A 25-fruit uniform environment at n_max 30 (faithful features)."""
    return MultiArmHarvestEnv(num_fruits=25, n_max=30)
