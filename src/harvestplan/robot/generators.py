"""Random robot descriptions: stacks of beams with any number of arms, for topology tests and benchmarks.

The paper's robot and the 12-arm one are data files (``robot/data``); :func:`random_robot`
makes others from a seed: ``num_groups`` beams each 0.8 m tall, stacked 0.5 m apart (so
neighbouring beams share 0.3 m of height, as on the paper's robot), and on each beam 1 to
``max_arms`` arms spread over the 1.2 m row with the safety distance ``d_x_m`` between
neighbouring reaches. Speeds, times and safety distances are the paper's (Table 1).
"""

from __future__ import annotations

import numpy as np

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.description import ArmSpec, GroupSpec, Robot

ROW_M = 1.2
BEAM_HEIGHT_M = 0.8
BEAM_STEP_M = 0.5


def random_robot(rng: np.random.Generator, *, min_groups: int = 2, max_groups: int = 6, min_arms: int = 1,
                 max_arms: int = 3, d_x_m: float = 0.20) -> Robot:
    """A robot of ``min_groups..max_groups`` beams, each with ``min_arms..max_arms`` arms (drawn per beam)."""
    if not 1 <= min_groups <= max_groups or not 1 <= min_arms <= max_arms:
        raise RobotDescriptionError("need 1 <= min_groups <= max_groups and 1 <= min_arms <= max_arms")
    if (max_arms - 1) * d_x_m >= ROW_M:
        raise RobotDescriptionError(f"{max_arms} arms do not fit a {ROW_M} m row with d_x_m={d_x_m}")
    num_groups = int(rng.integers(min_groups, max_groups + 1))
    groups, arm_id = [], 0
    for g in range(num_groups):
        k = int(rng.integers(min_arms, max_arms + 1))
        arms = []
        for j in range(k):
            arm_id += 1
            arms.append(ArmSpec(f"Arm-{arm_id}", j * d_x_m, ROW_M - (k - 1 - j) * d_x_m))
        z_lo = (num_groups - 1 - g) * BEAM_STEP_M
        groups.append(GroupSpec(f"G{g + 1}", z_lo, z_lo + BEAM_HEIGHT_M, tuple(arms)))
    shape = "x".join(str(len(gr.arms)) for gr in groups)
    return Robot(f"random-{shape}", tuple(groups), d_x_m=d_x_m)
