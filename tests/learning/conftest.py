"""Fixtures of the learning tests: one thread, tiny training configs and a tiny trained run."""

from __future__ import annotations

import pytest
import torch

from harvestplan.learning.config import TrainConfig, config_from_dict

torch.set_num_threads(1)


def tiny_config(network: str = "fruit_attention", *, steps: int = 128, teacher: str = "greedy", n_max: int = 30) -> TrainConfig:
    """A few hundred steps over the three curriculum modes, small networks, 2 env copies."""
    third = max(steps // 4, 32)
    return config_from_dict({
        "preset": "cpu", "network": network, "n_max": n_max, "eval_every_steps": 10_000,
        "checkpoint_every_steps": 64, "eval_scenes": 2,
        "ppo": {"n_envs": 2, "n_steps": 32, "batch_size": 32, "n_epochs": 1},
        "net": {"d_model": 16, "num_layers": 1, "num_heads": 2, "num_tokens": 4, "token_dim": 8, "features_dim": 32},
        "bc": {"teacher": teacher, "episodes": 2, "epochs": 1, "batch_size": 64, "dagger_rounds": 1,
               "dagger_episodes": 1, "dagger_epochs": 1},
        "stages": [
            {"name": "fixed", "mode": "fixed", "steps": third, "min_fruits": 12, "max_fruits": 12},
            {"name": "counts", "mode": "counts", "steps": third, "min_fruits": 5, "max_fruits": 12},
            {"name": "random", "mode": "random", "steps": steps - 2 * third, "min_fruits": 5, "max_fruits": 12,
             "p_two_attempts": 0.2},
        ],
    })


@pytest.fixture()
def make_config():
    """The :func:`tiny_config` factory."""
    return tiny_config


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A finished tiny fruit-attention run (BC from greedy + 128 PPO steps): ``(config, out_dir, result)``."""
    from harvestplan.learning.train import train

    cfg = tiny_config()
    out = tmp_path_factory.mktemp("tiny_run")
    return cfg, out, train(cfg, out, progress=False)
