"""A toy-budget MaskablePPO run on the Gymnasium env."""

from __future__ import annotations

import numpy as np
import torch
from sb3_contrib import MaskablePPO
from sb3_contrib.common.maskable.evaluation import evaluate_policy

from harvestplan.game import MultiArmHarvestEnv


def test_maskable_ppo_learns_a_few_hundred_steps():
    """MaskablePPO trains for 256 steps with a tiny net and its masked policy finishes episodes."""
    torch.set_num_threads(1)
    env = MultiArmHarvestEnv(num_fruits=(6, 10), n_max=10)
    model = MaskablePPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=2, seed=0,
                        policy_kwargs={"net_arch": [16]}, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(256)
    after = list(model.policy.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(after, before))
    mean_return, _ = evaluate_policy(model, env, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean_return) and mean_return > 50.0  # +100 for finishing, minus time
