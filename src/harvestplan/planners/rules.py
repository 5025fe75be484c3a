"""Simple online rules: uniformly random valid decisions, and nearest available fruit."""

from __future__ import annotations

import numpy as np

from harvestplan.planners.base import OnlinePlanner
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.simulator import Simulator


class RandomPlanner(OnlinePlanner):
    """Uniformly random valid decision whenever a group waits (the paper's "random" row, Table 2)."""

    name = "random"
    warm_ups = ()  # the simulator's only

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        choices = np.argwhere(sim.available_mask())
        f, a = choices[rng.integers(len(choices))]
        return int(f), int(a)


class NearestPlanner(OnlinePlanner):
    """The waiting group sends the arm that can start soonest to the nearest available fruit.

    "Nearest" is the eq. 4 approach time from the arm's resting pose (x and beam z); a
    deterministic baseline and the rule of the first demo.
    """

    name = "nearest"
    warm_ups = ()  # the simulator's only

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        from harvestplan.robot.kinematics import axis_time

        g = sim.deciding_group
        mask = sim.available_mask()
        pose = sim.arm_positions()
        arms = sim.group_arms(g)
        r = sim.robot
        best, choice = np.inf, (0, 0)
        for f, a in np.argwhere(mask):
            p = public_scene.positions_m[f]
            q = pose[arms.start + a]
            t = max(axis_time(p[0] - q[0], r.axis_x.v_max_mps, r.axis_x.a_max_mps2),
                    axis_time(p[2] - q[2], r.axis_z.v_max_mps, r.axis_z.a_max_mps2))
            t = max(t, float(ks.arm_avails_s(sim.state)[arms.start + a]) - sim.now_s)  # arm still placing
            if t < best - 1e-12:
                best, choice = t, (int(f), int(a))
        return choice
