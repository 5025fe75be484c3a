"""Episodes of the Gymnasium env: ending, seeding, padding, capacity, passes."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import FruitCapacityError, HarvestPlanError
from harvestplan.game import MultiArmHarvestEnv
from harvestplan.scene.generators import uniform_scene
from harvestplan.sim import state as ks

from game_helpers import masked_random_action, run_random_episode


@pytest.mark.parametrize("kwargs", [
    dict(num_fruits=25, n_max=25),
    dict(num_fruits=(1, 20), n_max=20, generator="clustered", dynamic=True),
    dict(num_fruits=15, n_max=20, extra_features=True, dynamic=True, p_two_attempts=1.0),
])
def test_random_masked_policy_always_ends(kwargs):
    """A random masked policy ends every episode by completion, never needing k_max."""
    env = MultiArmHarvestEnv(**kwargs)
    for seed in range(5):
        records, info = run_random_episode(env, seed, policy_seed=seed)
        assert records[-1][2] and not records[-1][3]
        assert info["metrics"]["remaining"] == 0
        assert info["r_harvested"] == 100.0


def test_every_nonterminal_state_has_a_valid_action():
    """While the episode runs, the joint mask always has at least one available action."""
    env = MultiArmHarvestEnv(num_fruits=(2, 20), n_max=20, dynamic=True, p_two_attempts=0.5)
    rng = np.random.default_rng(1)
    for seed in range(5):
        env.reset(seed=seed)
        done = False
        while not done:
            assert env.action_masks().any()
            _, _, term, trunc, _ = env.step(masked_random_action(env, rng))
            done = term or trunc
        assert not env.action_masks().any()


def test_k_max_truncates_with_penalty():
    """Passing forever truncates at k_max with the -50 term."""
    env = MultiArmHarvestEnv(num_fruits=5, n_max=8, k_max=30)
    env.reset(seed=0)
    padding_action = 7 * env.obs_layout.max_arms_per_group  # fruit row 7 is padding
    steps, trunc, info = 0, False, {}
    while not trunc:
        obs_before = env.simulator.snapshot()
        _, r, term, trunc, info = env.step(padding_action)
        steps += 1
        assert not term and info["passed"]
        assert np.array_equal(env.simulator.snapshot().arrays[1], obs_before.arrays[1])
    assert steps == 30 and info["r_truncation"] == -50.0 and info["metrics"]["truncated"]


def test_pass_leaves_state_and_counts_a_step():
    """An unavailable in-range action is a pass: same observation, one more step, zero reward."""
    env = MultiArmHarvestEnv(num_fruits=6, n_max=6)
    obs0, _ = env.reset(seed=2)
    mask = env.joint_action_masks().reshape(6, -1)
    f, arm = np.argwhere(~mask)[0]  # some fruit out of some arm's reach, or both arms' range
    a = env.action_codec.encode(int(f), int(arm))
    obs1, r, term, trunc, info = env.step(a)
    assert info["passed"] and r == 0.0 and not (term or trunc)
    assert np.array_equal(obs0, obs1) and env.simulator.steps == 1


def test_same_seed_same_episode():
    """Equal seeds give identical scenes, observations, rewards and actions."""
    kwargs = dict(num_fruits=(5, 20), n_max=20, dynamic=True, extra_features=True)
    a, _ = run_random_episode(MultiArmHarvestEnv(**kwargs), seed=11, policy_seed=3)
    b, _ = run_random_episode(MultiArmHarvestEnv(**kwargs), seed=11, policy_seed=3)
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert np.array_equal(ra[0], rb[0]) and ra[1:] == rb[1:]


def test_different_seeds_differ():
    """Different seeds draw different scenes."""
    env = MultiArmHarvestEnv(num_fruits=10, n_max=10)
    o1, _ = env.reset(seed=1)
    o2, _ = env.reset(seed=2)
    assert not np.array_equal(o1, o2)


def test_padding_20_fruits_in_50():
    """A 20-fruit scene in n_max=50 has 30 padding rows of status invalid that are never valid actions."""
    env = MultiArmHarvestEnv(num_fruits=20, n_max=50)
    obs, _ = env.reset(seed=0)
    lay = env.obs_layout
    fr = lay.fruits(obs)
    inv = lay.fruit_index(f"status_is_{ks.invalid_status(env.robot.num_arms)}")
    assert np.all(fr[20:, inv] == 1.0) and np.all(fr[20:, :3] == 0.0) and np.all(fr[20:, 3] == 1.0)
    assert np.all(fr[:20, inv] == 0.0)
    mask = env.joint_action_masks().reshape(50, -1)
    assert not mask[20:].any() and mask[:20].any()
    records, info = run_random_episode(env, seed=0)
    assert info["metrics"]["picked"] == 20


def test_too_many_fruits_for_n_max_is_a_clear_error(paper):
    """Scenes larger than n_max raise FruitCapacityError, at construction or at reset."""
    with pytest.raises(FruitCapacityError, match="n_max=10"):
        MultiArmHarvestEnv(num_fruits=(5, 11), n_max=10)
    with pytest.raises(FruitCapacityError):
        MultiArmHarvestEnv(scene=uniform_scene(paper, 12, np.random.default_rng(0)), n_max=10)
    env = MultiArmHarvestEnv(num_fruits=5, n_max=10)
    with pytest.raises(FruitCapacityError):
        env.reset(options={"scene": uniform_scene(paper, 11, np.random.default_rng(0))})
    assert issubclass(FruitCapacityError, HarvestPlanError)


def test_step_after_end_raises(env25):
    """Stepping a finished episode is an error that says to reset."""
    run_random_episode(env25, seed=0)
    with pytest.raises(HarvestPlanError, match="reset"):
        env25.step(0)


def test_unreachable_scene_is_rejected(paper):
    """A fixed scene with no reachable fruit is an error, not an empty episode."""
    from harvestplan.scene.scene import Scene

    env = MultiArmHarvestEnv(scene=Scene(np.array([[5.0, 0.1, 1.0]])), n_max=4)
    with pytest.raises(HarvestPlanError, match="reach"):
        env.reset(seed=0)
