"""Behaviour cloning: online and offline teachers, DAgger driving, demonstration files."""

from __future__ import annotations

import numpy as np

from harvestplan.learning.bc import load_demos, merge, record_teacher, save_demos
from harvestplan.learning.config import StageConfig

STAGE = StageConfig(name="t", mode="random", steps=1, min_fruits=6, max_fruits=10)


def test_offline_teacher_plans_are_replayed_as_valid_decisions(paper):
    """A plan teacher's replayed decisions are all available actions, one per decision step."""
    d = record_teacher(paper, 12, STAGE, "greedy-plan", 2, seed=0)
    assert d.offline and len(d) > 0
    assert d.masks[np.arange(len(d)), d.actions].all()


def test_dagger_driver_decides_and_teacher_labels(paper):
    """With a driver, the executed actions are the driver's, the labels still the teacher's."""
    calls = []

    def driver(sim, public):
        f, a = map(int, np.argwhere(sim.available_mask())[-1])
        calls.append((f, a))
        return f, a

    d = record_teacher(paper, 12, STAGE, "greedy", 1, seed=1, driver=driver)
    assert len(calls) == len(d) and not d.offline
    assert d.masks[np.arange(len(d)), d.actions].all()


def test_demonstrations_round_trip(paper, tmp_path):
    """Saved demonstrations load back equal, without pickle."""
    d = merge([record_teacher(paper, 12, STAGE, "greedy", 1, seed=2)])
    save_demos(tmp_path / "d.npz", d)
    e = load_demos(tmp_path / "d.npz")
    np.testing.assert_array_equal(d.obs, e.obs)
    np.testing.assert_array_equal(d.actions, e.actions)
    np.testing.assert_array_equal(d.returns(0.9), e.returns(0.9))
    assert e.offline == d.offline


def test_undiscounted_return_is_the_episode_reward_sum(paper):
    """With gamma 1 the first return of each episode is the sum of that episode's rewards."""
    d = record_teacher(paper, 12, STAGE, "greedy", 2, seed=3)
    g = d.returns(1.0)
    for ep in np.unique(d.episodes):
        idx = np.flatnonzero(d.episodes == ep)
        assert abs(g[idx[0]] - d.rewards[idx].sum()) < 1e-3


def test_lns_teacher_with_an_iteration_stop_records_the_same_demonstrations_twice(paper):
    """teacher_iterations makes the LNS teacher deterministic: same seed, same labels and rewards."""
    a, b = (record_teacher(paper, 12, STAGE, "lns", 2, seed=4, teacher_iterations=3) for _ in range(2))
    assert a.offline and len(a) > 0
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.rewards, b.rewards)
