"""Planning from any simulator state: the arrays a search planner evaluates plans on.

A :class:`PlanningState` is a frozen copy of a simulator's dynamic state (arm and beam
poses, busy-until times, fruit statuses) together with the planner's *public* view of the
scene: observed positions, fruits not yet detected unknown (``appear = inf``) and every
attempt that has not failed yet assumed to succeed. Every offline planner plans on one:

* at the start of a run (:meth:`PlanningState.from_scene`): the robot at its ready pose,
* in the middle of a run (:meth:`PlanningState.from_simulator`): what replanning needs.

Plans are evaluated with :func:`run_from`, which restores copies of the arrays and calls
:func:`harvestplan.sim.core.run_plan_kernel`, i.e. the one simulator kernel: no planner
holds a second copy of the time model. Plans in kernel form are ``q_fruit [G, L]``,
``q_arm [G, L]`` (global arm ids) and ``q_len [G]`` (see :meth:`harvestplan.sim.plan.Plan.to_arrays`).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from harvestplan.planners.base import OfflinePlanner
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator


@njit(cache=True)
def run_from(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, rp: np.ndarray, arm_f0: np.ndarray,
             grp_f0: np.ndarray, grp_i0: np.ndarray, fruit_i0: np.ndarray, misc0: np.ndarray, pos: np.ndarray,
             need: np.ndarray, drop: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray,
             arm_group: np.ndarray, k_max: int) -> float:
    """Makespan of a plan run by the kernel from copies of a state (the state is not changed)."""
    arm_f = arm_f0.copy()
    grp_f = grp_f0.copy()
    grp_i = grp_i0.copy()
    fruit_i = fruit_i0.copy()
    misc = misc0.copy()
    return core.run_plan_kernel(qf, qa, ql, rp, arm_f, grp_f, grp_i, fruit_i, pos, need, drop, appear, reach,
                                grp_off, arm_group, misc, k_max)


@dataclass(frozen=True, eq=False)
class PlanningState:
    """A simulator state as a planner may see it (arrays in kernel layout, see :mod:`harvestplan.sim.core`).

    Attributes:
        robot: Robot description.
        rp: Kernel robot parameters.
        arm_f, grp_f, grp_i, fruit_i, misc: Dynamic state (copies; never mutated).
        pos: Public fruit positions ``[n, 3]``.
        need, drop, appear: Public view: every pending attempt succeeds, nothing drops,
            undetected fruits have ``appear = inf``.
        reach: ``[n, A]`` reachability of the public positions.
        now_s: Time of the pending decision.
        k_max: Decision-step limit of the run.
    """

    robot: Robot
    rp: np.ndarray
    arm_f: np.ndarray
    grp_f: np.ndarray
    grp_i: np.ndarray
    fruit_i: np.ndarray
    misc: np.ndarray
    pos: np.ndarray
    need: np.ndarray
    drop: np.ndarray
    appear: np.ndarray
    reach: np.ndarray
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
        fruit_i = sim.fruit_i.copy()
        pos = np.ascontiguousarray(public_scene.positions_m, dtype=np.float64)
        need = fruit_i[:, core.FI_ATTEMPTS].astype(np.int64) + 1
        appear = np.where(sim.appear <= now + core.EPS, 0.0, np.inf)
        return cls(sim.robot, sim.rp.copy(), sim.arm_f.copy(), sim.grp_f.copy(), sim.grp_i.copy(), fruit_i,
                   sim.misc.copy(), pos, need, np.zeros(sim.num_fruits, dtype=np.int64), appear,
                   np.ascontiguousarray(sim.reach & sim.robot.reach_matrix(pos)), float(now), sim.k_max)

    # ----- views ---------------------------------------------------------------------------
    @property
    def num_fruits(self) -> int:
        """Fruits in the scene (all of them, whatever their status)."""
        return int(self.pos.shape[0])

    @property
    def num_arms(self) -> int:
        """Arms of the robot."""
        return self.robot.num_arms

    @property
    def num_groups(self) -> int:
        """Groups of the robot."""
        return self.robot.num_groups

    @property
    def grp_off(self) -> np.ndarray:
        """Group arm offsets ``[G + 1]``."""
        return self.robot.group_arm_offsets

    @property
    def arm_group(self) -> np.ndarray:
        """Group of every arm ``[A]``."""
        return self.robot.arm_group

    def open_fruits(self) -> np.ndarray:
        """Fruits a plan from this state must cover: available now and reachable, ids ``[m]``."""
        st = self.fruit_i[:, core.FI_STATUS]
        A = self.num_arms
        terminal = ((st >= 1) & (st <= A)) | (st == 2 * A + 1)
        ok = ~terminal & (self.fruit_i[:, core.FI_INFLIGHT] == 0) & (self.appear <= self.now_s + core.EPS)
        return np.flatnonzero(ok & self.reach.any(axis=1)).astype(np.int64)

    def makespan(self, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> float:
        """Simulated makespan of a plan in kernel form, run from this state."""
        return float(run_from(qf, qa, ql, self.rp, self.arm_f, self.grp_f, self.grp_i, self.fruit_i, self.misc,
                              self.pos, self.need, self.drop, self.appear, self.reach, self.grp_off,
                              self.arm_group, self.k_max))

    def plan_makespan(self, plan: Plan) -> float:
        """Simulated makespan of ``plan`` run from this state."""
        return self.makespan(*plan.to_arrays())

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """``(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, need, drop, appear, reach, grp_off, arm_group)``."""
        return (self.rp, self.arm_f, self.grp_f, self.grp_i, self.fruit_i, self.misc, self.pos, self.need,
                self.drop, self.appear, self.reach, self.grp_off, self.arm_group)


def plan_from_arrays(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> Plan:
    """A :class:`Plan` from kernel-form queues."""
    return Plan.from_lists([[(int(qf[g, i]), int(qa[g, i])) for i in range(int(ql[g]))] for g in range(len(ql))])


class StatePlanner(OfflinePlanner):
    """An offline planner that can plan from any :class:`PlanningState` (so it can replan mid-run)."""

    @abstractmethod
    def plan_state(self, state: PlanningState, rng: np.random.Generator,
                   time_budget_s: float | None) -> tuple[Plan, dict[str, Any]]:
        """A plan covering ``state.open_fruits()`` and an info dict."""

    def plan(self, robot: Robot, scene: Scene, rng: np.random.Generator,
             time_budget_s: float | None) -> tuple[Plan, dict[str, Any]]:
        return self.plan_state(PlanningState.from_scene(robot, scene), rng, time_budget_s)
