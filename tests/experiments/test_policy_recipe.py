"""The report's label of the ppo row is read from the policy files, not typed in."""

from __future__ import annotations

import json


def test_shipped_label_is_the_shipped_files_recipe():
    """The ppo row names the shipped policy's teacher and PPO steps as its JSON records them."""
    from harvestplan.experiments.report import method_label
    from harvestplan.learning.policy_files import shipped_policy_path

    meta = json.loads(shipped_policy_path().with_suffix(".json").read_text(encoding="utf-8"))
    label = method_label("ppo")
    assert "not the paper's method" in label
    if meta.get("expert_best_round") is None:
        assert f"{meta['step'] / 1000:g} k PPO steps" in label


def test_recipe_follows_the_parent_lineage():
    """An expert-iteration policy started from a cloned + PPO policy names both steps, oldest first."""
    from harvestplan.experiments.report import policy_recipe

    meta = {"config": {"preset": "cpu-pilot", "bc": {"teacher": ""}}, "expert_best_round": 3,
            "parent": {"preset": "cpu", "teacher": "lns", "step": 180000, "expert_round": None}}
    assert policy_recipe(meta) == ("LNS cloning, 180 k PPO steps, then 3 rounds of rollout expert iteration "
                                   "(DAgger, 10-200 fruits, several robots)")
