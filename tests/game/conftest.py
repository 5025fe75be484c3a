"""Fixtures of the Markov game tests: small environments (helpers: ``game_helpers.py``)."""

from __future__ import annotations

import pytest

from harvestplan.game import MultiArmHarvestEnv


@pytest.fixture()
def env25() -> MultiArmHarvestEnv:
    """A 25-fruit uniform environment at n_max 30 (faithful features)."""
    return MultiArmHarvestEnv(num_fruits=25, n_max=30)
