"""The learned planners' kernels are compiled by their warm-up, before any clock starts."""

from __future__ import annotations

import pytest

from harvestplan.learning import fast_net
from harvestplan.learning.policy_planner import PPOPlanner
from harvestplan.util.jit import compiled


@pytest.mark.skipif(not compiled(), reason="interpreted kernels: nothing to compile")
def test_ppo_warm_up_compiles_the_network_forward():
    """PPOPlanner.warm_up leaves the per-fruit forward compiled, so a first plan's calc time has no compilation."""
    PPOPlanner().warm_up()
    assert fast_net._forward.signatures, "the forward was not compiled by the warm-up"
