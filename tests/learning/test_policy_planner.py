"""The ppo planners: the shipped policy solves scenes; best-of-k; clear errors only when used."""

from __future__ import annotations

import pytest

from harvestplan.errors import PolicyFileError
from harvestplan.learning.policy_files import shipped_policy_path
from harvestplan.planners.registry import available_planners, get_planner


def test_registered():
    """ppo and ppo-best-of-k are in the registry."""
    assert {"ppo", "ppo-best-of-k"} <= set(available_planners())


@pytest.mark.skipif(not shipped_policy_path().with_suffix(".json").exists(), reason="no shipped policy yet")
def test_shipped_policy_solves_a_25_fruit_scene(paper, scene25):
    """The shipped policy picks every reachable fruit of a 25-fruit scene, greedy and best-of-4."""
    for name, kw in (("ppo", {}), ("ppo-best-of-k", {"k": 4})):
        res = get_planner(name, **kw).solve(paper, scene25, seed=0).result
        assert res.remaining == 0 and res.picked == 25 - res.invalid and res.makespan_s > 0


def test_best_of_k_replans_in_dynamic_scenes(tiny_run, paper, dyn_scene25):
    """Best-of-k with a trained policy finishes a dynamic scene with nothing left."""
    _, out, _ = tiny_run
    res = get_planner("ppo-best-of-k", k=3, policy=out / "checkpoints" / "best").solve(paper, dyn_scene25, seed=1).result
    assert res.remaining == 0


def test_greedy_decoding_is_deterministic(tiny_run, paper, scene25):
    """Greedy decoding gives the same plan with any seed."""
    _, out, _ = tiny_run
    p = get_planner("ppo", policy=out / "checkpoints" / "best")
    a, b = p.solve(paper, scene25, seed=0), p.solve(paper, scene25, seed=5)
    assert a.plan == b.plan


def test_missing_policy_errors_only_when_used(tmp_path, paper, scene25):
    """Asking for a missing policy file builds the planner but fails with PolicyFileError when it runs."""
    p = get_planner("ppo", policy=tmp_path / "none")
    with pytest.raises(PolicyFileError):
        p.solve(paper, scene25)
