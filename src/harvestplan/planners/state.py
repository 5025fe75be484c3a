"""Planning from any simulator state: the arrays a search planner evaluates plans on.

A :class:`PlanningState` is a frozen copy of a simulator's dynamic state (arm and beam
poses, busy-until times, fruit statuses) together with the planner's *public* view of the
scene: observed positions, fruits not yet detected unknown (``appear = inf``) and every
attempt that has not failed yet assumed to succeed. Every offline planner plans on one:

* at the start of a run (:meth:`PlanningState.from_scene`): the robot at its ready pose,
* in the middle of a run (:meth:`PlanningState.from_simulator`): what replanning needs.

Plans are evaluated with :func:`harvestplan.sim.plan_run.run_plan_from` on the state's
:class:`harvestplan.sim.state.KernelState`, i.e. the one simulator kernel: no planner holds a
second copy of the time model. Plans in kernel form are ``q_fruit [G, L]``, ``q_arm [G, L]``
(global arm ids) and ``q_len [G]`` (see :meth:`harvestplan.sim.plan.Plan.to_arrays`).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.planners.base import OfflinePlanner
from harvestplan.planners.stop import StoppingCriterion
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import plan_run
from harvestplan.sim import state as ks
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import KernelState


@dataclass(frozen=True, eq=False)
class PlanningState:
    """A simulator state as a planner may see it.

    Attributes:
        robot: Robot description.
        kernel: The kernel state of the planner's public view (copies; never mutated): every
            pending attempt succeeds, nothing drops, undetected fruits have ``appear = inf``,
            positions are the observed ones and ``reach`` is theirs.
        now_s: Time of the pending decision.
        k_max: Decision-step limit of the run.
    """

    robot: Robot
    kernel: KernelState
    now_s: float
    k_max: int

    @classmethod
    def from_scene(cls, robot: Robot, public_scene: Scene, *, k_max: int | None = None) -> PlanningState:
        """The start of a run on ``public_scene`` (the robot at its ready pose)."""
        return cls.from_simulator(Simulator(robot, public_scene, k_max=k_max, record_trace=False), public_scene)

    @classmethod
    def from_simulator(cls, sim: Simulator, public_scene: Scene) -> PlanningState:
        """The current state of ``sim`` seen through ``public_scene`` (observed positions only).

        Hidden facts are replaced by the planner's assumptions: the next attempt of every
        fruit (including those in flight) succeeds, and fruits not detected by ``sim.now_s``
        are unknown.
        """
        now = sim.now_s
        live = ks.with_dynamic_copies(sim.state)
        pos = ks.kernel_array(public_scene.positions_m, np.float64)
        need = ks.attempts_made(live).astype(np.int64) + 1
        kernel = ks.replace_fields(live, rp=sim.rp.copy(), pos=pos, need=need,
                                   drop=np.zeros(sim.num_fruits, dtype=np.int64),
                                   appear=ks.public_appear(sim.appear, now),
                                   reach=ks.kernel_array(sim.reach & sim.robot.reach_matrix(pos), np.bool_))
        return cls(sim.robot, kernel, float(now), sim.k_max)

    # ----- views ---------------------------------------------------------------------------
    @property
    def num_fruits(self) -> int:
        """Fruits in the scene (all of them, whatever their status)."""
        return int(self.kernel.pos.shape[0])

    @property
    def num_arms(self) -> int:
        """Arms of the robot."""
        return self.robot.num_arms

    @property
    def num_groups(self) -> int:
        """Groups of the robot."""
        return self.robot.num_groups

    @property
    def pos(self) -> np.ndarray:
        """Public fruit positions ``[n, 3]``."""
        return self.kernel.pos

    @property
    def reach(self) -> np.ndarray:
        """``[n, A]`` reachability of the public positions."""
        return self.kernel.reach

    @property
    def rp(self) -> np.ndarray:
        """Kernel robot parameters (layout ``harvestplan.sim.state.RP_*``)."""
        return self.kernel.rp

    @property
    def grp_off(self) -> np.ndarray:
        """Group arm offsets ``[G + 1]``."""
        return self.robot.group_arm_offsets

    @property
    def arm_group(self) -> np.ndarray:
        """Group of every arm ``[A]``."""
        return self.robot.arm_group

    @property
    def steps(self) -> int:
        """Decision steps taken before this state."""
        return int(ks.steps(self.kernel))

    def open_fruits(self) -> np.ndarray:
        """Fruits a plan from this state must cover: available now and reachable, ids ``[m]``."""
        return ks.open_fruits(self.kernel, self.now_s)

    def makespan(self, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> float:
        """Simulated makespan of a plan in kernel form, run from this state."""
        return float(ks.call(plan_run.run_plan_from, self.kernel, qf, qa, ql, self.k_max))


def plan_from_arrays(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> Plan:
    """A :class:`Plan` from kernel-form queues."""
    return Plan.from_lists([[(int(qf[g, i]), int(qa[g, i])) for i in range(int(ql[g]))] for g in range(len(ql))])


class StatePlanner(OfflinePlanner):
    """An offline planner that can plan from any :class:`PlanningState` (so it can replan mid-run)."""

    @abstractmethod
    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        """A plan covering ``state.open_fruits()`` and an info dict (``stop`` None: the planner's default)."""

    def plan(self, robot: Robot, scene: Scene, rng: np.random.Generator,
             stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        return self.plan_state(PlanningState.from_scene(robot, scene), rng, stop)
