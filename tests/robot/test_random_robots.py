"""Random robot descriptions: valid, seeded, within the asked ranges."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.generators import random_robot


@pytest.mark.parametrize("seed", range(6))
def test_random_robots_are_valid_and_in_range(seed: int) -> None:
    """2-6 beams of 1-3 arms, the same robot for the same seed, every fruit height reachable by some beam."""
    a = random_robot(np.random.default_rng(seed))
    assert a == random_robot(np.random.default_rng(seed))
    assert 2 <= a.num_groups <= 6 and all(1 <= len(g.arms) <= 3 for g in a.groups)
    z = np.linspace(0.0, a.workspace_bounds()[2, 1], 50)
    assert all(any(g.z_min_m <= h <= g.z_max_m for g in a.groups) for h in z)


def test_impossible_ranges_are_errors() -> None:
    """Arm counts that cannot keep the safety distance, or empty ranges, raise RobotDescriptionError."""
    with pytest.raises(RobotDescriptionError):
        random_robot(np.random.default_rng(0), min_groups=3, max_groups=2)
    with pytest.raises(RobotDescriptionError):
        random_robot(np.random.default_rng(0), min_arms=7, max_arms=7)
