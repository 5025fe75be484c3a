"""One decision at a time from any online or replanning planner of the registry.

An online session cannot call ``planner.solve``: the robot, not a loop, says when a group
waits. :class:`Stepper` asks the planner for one decision whenever the robot asks:

* an :class:`~harvestplan.planners.base.OnlinePlanner` (``greedy``, ``nearest``, ``random``,
  ``ppo``, ``ppo-best-of-k``, ...) decides on the session's simulator; its ``begin`` runs
  again whenever the set of known fruits changed (planners precompute from the scene there);
* a :class:`~harvestplan.planners.replan.ReplanPlanner` (``*-replan``) follows its plan and
  plans again from the session's state when a failure or a new detection leaves a fruit
  outside it (:meth:`ReplanPlanner.decide`).

Offline planners with a fixed plan cannot follow a robot and are refused.
"""

from __future__ import annotations

import logging

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import OnlinePlanner, Planner
from harvestplan.planners.replan import ReplanPlanner
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.simulator import Simulator

log = logging.getLogger(__name__)


class Stepper:
    """Decisions of one planner for one session.

    Args:
        planner: An online or replanning planner instance.
        robot: The robot.
        rng: The session's random generator (the planner's only randomness).
    """

    def __init__(self, planner: Planner, robot: Robot, rng: np.random.Generator) -> None:
        if not isinstance(planner, OnlinePlanner | ReplanPlanner):
            raise HarvestPlanError(f"planner {planner.name!r} makes one fixed plan and cannot follow a robot; "
                                   "choose an online planner (greedy, ppo, ...) or a *-replan one")
        self.planner, self.robot, self.rng = planner, robot, rng
        self._begun_for = -1  # number of known fruits when begin last ran
        if isinstance(planner, ReplanPlanner):
            planner.reset_plan()
        else:  # the session's start: per-robot setup now, not in the first decision
            planner.prepare(robot)

    def invalidate(self) -> None:
        """The session changed outside the planner (a replayed decision): it starts afresh at the next one."""
        self._begun_for = -1
        if isinstance(self.planner, ReplanPlanner):
            self.planner.reset_plan()

    def decide(self, sim: Simulator, public: Scene, num_known: int) -> tuple[int, int] | None:
        """``(fruit_id, arm_local)`` for ``sim.deciding_group``, or None when it should wait."""
        mask = sim.available_mask()
        if not mask.any():
            return None
        p = self.planner
        if isinstance(p, ReplanPlanner):
            return p.decide(sim, public, self.rng)
        if self._begun_for != num_known:
            p.begin(self.robot, public, self.rng)
            self._begun_for = num_known
        f, a = p.decide(sim, public, self.rng)
        if not (0 <= f < mask.shape[0] and 0 <= a < mask.shape[1] and mask[f, a]):
            f, a = (int(v) for v in np.argwhere(mask)[0])
            log.warning("planner %s chose an unavailable decision; took fruit %d, arm %d instead", p.name, f, a)
        return int(f), int(a)
