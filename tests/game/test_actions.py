"""Action forms, their encoding and masks."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import ConfigError
from harvestplan.game import ActionCodec, MultiArmHarvestEnv


def test_flat_encoding_round_trips(paper):
    """action = fruit * M + arm_local and back."""
    codec = ActionCodec(paper, 10, "flat")
    assert codec.space.n == 20
    for f in range(10):
        for arm in range(2):
            a = codec.encode(f, arm)
            assert a == 2 * f + arm and codec.decode(a) == (f, arm)


def test_multi_form_masks_are_per_component(scene25):
    """The paper's MultiDiscrete form masks each component and offers the joint mask separately."""
    env = MultiArmHarvestEnv(scene=scene25, n_max=30, action_form="multi")
    env.reset(seed=0)
    joint = env.joint_action_masks().reshape(30, 2)
    m = env.action_masks()
    assert m.shape == (32,)
    assert np.array_equal(m[:30], joint.any(axis=1)) and np.array_equal(m[30:], joint.any(axis=0))
    f, arm = np.argwhere(joint)[0]
    _, _, _, _, info = env.step(np.array([f, arm]))
    assert not info["passed"] and info["fruit_id"] == f


def test_mask_equals_simulator_available_mask(env25):
    """The joint mask is the simulator's available_mask, padded."""
    env25.reset(seed=4)
    rng = np.random.default_rng(0)
    done = False
    while not done:
        sim = env25.simulator
        m = sim.available_mask()
        joint = env25.joint_action_masks().reshape(30, 2)
        assert np.array_equal(joint[:25, : m.shape[1]], m) and not joint[25:].any()
        _, _, term, trunc, _ = env25.step(int(rng.choice(np.flatnonzero(joint.reshape(-1)))))
        done = term or trunc


def test_unknown_action_form_is_rejected(paper):
    """An unknown action form is a ConfigError naming the choices."""
    with pytest.raises(ConfigError, match="flat"):
        ActionCodec(paper, 5, "pairs")
