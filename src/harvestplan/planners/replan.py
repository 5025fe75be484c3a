"""Replanning for dynamic scenes: follow a plan, and plan again when the world changes.

:class:`ReplanPlanner` wraps any :class:`harvestplan.planners.state.StatePlanner`. It plans
once on the public scene, then drives the simulator with that plan (the same rule as
:func:`harvestplan.sim.plan.execute_plan`: a waiting group takes its next queue entry whose
fruit is available, and finishes when its queue runs out; when replanning, a group whose
queue has run out waits for the next event instead, :meth:`Simulator.yield_turn`). With ``replan=True``, whenever a
group waits and some available fruit is not in the rest of the plan (an attempt has failed,
MODEL.md sec. 6, or a new fruit was detected), it replans **all** available fruits from the
simulator's current state (:meth:`PlanningState.from_simulator`: current arm and beam poses
and busy times; hidden facts replaced by the planner's assumptions) within
``replan_stop`` (or the caller's ``stop``), a fresh copy per call.

``replan=False`` reproduces the paper's GA behaviour (Table 3): the fixed plan does not react
to failures, so failed fruits stay on the tree. Its result equals the wrapped planner's
:meth:`solve` (a test pins this).
"""

from __future__ import annotations

import time

import numpy as np

from harvestplan.planners.base import Planner, PlanResult, realised_plan
from harvestplan.planners.state import PlanningState, StatePlanner
from harvestplan.planners.stop import StoppingCriterion, fresh
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import Plan
from harvestplan.sim.simulator import Simulator


class ReplanPlanner(Planner):
    """Follow an offline planner's plan; replan the remaining fruits on failures and new fruits.

    Args:
        base: The offline planner that makes (and remakes) the plan.
        replan: Replan on events (False: the fixed plan of the paper's GA).
        replan_stop: Stopping rule of each replanning call when ``solve`` gets no ``stop``
            (a template, copied per call; None: the planner's default).
        name: Registry name of the wrapper.
    """

    def __init__(self, base: StatePlanner, *, replan: bool = True, replan_stop: StoppingCriterion | None = None,
                 name: str | None = None) -> None:
        self.base = base
        self.replan = bool(replan)
        self.replan_stop = replan_stop
        self._template = replan_stop
        self._plan: Plan | None = None
        self.name = name or (f"{base.name}-replan" if replan else base.name)

    def _needs_replan(self, plan: Plan, sim: Simulator, public_scene: Scene) -> bool:
        pending = {f for g, q in enumerate(plan.queues) for f, _ in q[self._ptr[g]:]}
        open_now = PlanningState.from_simulator(sim, public_scene).open_fruits()
        return any(int(f) not in pending for f in open_now)

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator,
              stop: StoppingCriterion | None = None) -> dict:
        """Plan once on the public scene; returns the base planner's info.

        ``stop`` (copied per call) then also bounds every replan; None: the planner's default
        for this plan and ``replan_stop`` for the replans.
        """
        self._template = self.replan_stop if stop is None else stop
        self._plan, info = self.base.plan(robot, public_scene, rng, None if stop is None else fresh(stop))
        self._ptr = [0] * robot.num_groups
        self.replans = 0
        return info

    def reset_plan(self) -> None:
        """Forget the plan: the next :meth:`decide` plans from the simulator's state (online sessions)."""
        self._plan = None
        self.replans = 0

    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int] | None:
        """The next ``(fruit_id, arm_local)`` of ``sim.deciding_group``, or None when its plan has none."""
        if self._plan is None or (self.replan and self._needs_replan(self._plan, sim, public_scene)):
            state = PlanningState.from_simulator(sim, public_scene)
            self._plan, _ = self.base.plan_state(state, rng, None if self._template is None else fresh(self._template))
            self._ptr = [0] * sim.num_groups
            self.replans += 1
        g = sim.deciding_group
        mask = sim.available_mask(g)
        lo = int(sim.grp_off[g])
        q = self._plan.queues[g]
        while self._ptr[g] < len(q):
            f, a = q[self._ptr[g]]
            self._ptr[g] += 1
            if mask[f, a - lo]:
                return f, a - lo
        return None

    def solve(self, robot: Robot, scene: Scene, *, seed: int = 0, stop: StoppingCriterion | None = None,
              k_max: int | None = None) -> PlanResult:
        from harvestplan.planners.base import check_solve_args

        seed, _ = check_solve_args(robot, scene, seed, None)
        rng = np.random.default_rng(seed)
        self.base.warm_up()
        public = scene.public()
        sim = Simulator(robot, scene, k_max=k_max)
        t0 = time.perf_counter()
        info = self.begin(robot, public, rng, stop)
        calc = time.perf_counter() - t0
        lb = info.get("lower_bound_s")
        while not sim.done:
            t0 = time.perf_counter()
            chosen = self.decide(sim, public, rng)
            calc += time.perf_counter() - t0
            if chosen is None:
                # a fixed plan is over for this group; a replanning one may still get work
                # (a failed attempt, a late detection), so the group waits for the next event
                sim.yield_turn() if self.replan else sim.finish_group()
            else:
                sim.decide(*chosen)
        result = sim.result().with_planning_time(calc)
        return PlanResult(self.name, result, realised_plan(result, robot), lb, {"replans": self.replans})
