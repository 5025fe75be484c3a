"""One interface for every planner, offline or online, learned or not.

Every planner is called the same way::

    planner = get_planner("greedy")            # from the registry (harvestplan.planners.registry)
    out = planner.solve(robot, scene, seed=0, stop=MaxIterations(500))   # stop: None = the planner's default
    out.result.makespan_s, out.result.planning_time_s, out.plan

A search planner runs until its stopping rule (:mod:`harvestplan.planners.stop`) says so;
planners that do not search (random, nearest, greedy, ppo) accept ``stop`` and ignore it.
The numba kernels are compiled (or loaded from numba's cache) by
:func:`harvestplan.planners.warmup.warm_up` before the clock starts, so compilation never
counts in the calculation time and never eats a budget (each module with kernels registers
its own warm-up; this one the simulator's).

* An **offline** planner (:class:`OfflinePlanner`) sees only ``scene.public()`` (observed
  positions, one attempt per fruit, no late detections), returns a :class:`Plan`, and the
  plan is then executed on the true scene by the simulator: the way the paper evaluates the
  GA of its ref. [32].
* An **online** planner (:class:`OnlinePlanner`) makes a decision whenever a group waits
  (Algorithm 1); it sees the simulator's state as the robot would (statuses, outcomes of
  finished attempts), but positions only as observed.

Both run through :func:`harvestplan.sim.plan.execute_plan` or :func:`run_online`, i.e. the
one simulator. ``PlanResult.plan`` is the realised plan (what was actually attempted, in
order), which the CLI exports for a controller.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harvestplan.planners.stop import StoppingCriterion
from harvestplan.planners.warmup import ALWAYS, register_warm_up, warm_up
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.plan import Plan, execute_plan
from harvestplan.sim.simulator import Simulator
from harvestplan.util.validate import MAX_SCENE_FRUITS, BadOptionError, check_budget, check_seed


@dataclass(frozen=True)
class PlanResult:
    """What a planner returns.

    Attributes:
        planner: Registry name of the planner.
        result: Simulated metrics (with trace) of executing the plan on the true scene;
            ``result.planning_time_s`` is the planner's calculation time.
        plan: The realised plan (per group, the (fruit, arm) picks attempted, in order).
        lower_bound_s: A proven lower bound on the makespan, when the planner computes one.
        info: Planner-specific extras (iterations, solver status, ...).
    """

    planner: str
    result: SimResult
    plan: Plan
    lower_bound_s: float | None = None
    info: dict[str, Any] = field(default_factory=dict)


def realised_plan(result: SimResult, robot: Robot) -> Plan:
    """The plan that was actually executed, read from a trace (attempts in decision order)."""
    assert result.trace is not None, "realised_plan needs a recorded trace"
    queues: list[list[tuple[int, int]]] = [[] for _ in range(robot.num_groups)]
    for at in sorted(result.trace.attempts, key=lambda a: (a.decided_s, a.start_s)):
        queues[int(robot.arm_group[at.arm_id])].append((at.fruit_id, at.arm_id))
    return Plan.from_lists(queues)


class Planner(ABC):
    """Base class: ``solve(robot, scene, seed, stop) -> PlanResult``."""

    name: str = "planner"
    # modules whose registered kernel warm-ups this planner needs (harvestplan.planners.warmup);
    # None: every registered one (the safe default for a planner that does not say)
    warm_ups: tuple[str, ...] | None = None

    def warm_up(self) -> None:
        """Compile (or load) the kernels this planner runs, before its clock starts."""
        if self.warm_ups is None:
            warm_up()
        else:
            warm_up(ALWAYS, *self.warm_ups)

    def provenance(self) -> dict[str, Any]:
        """What besides the code decides this planner's plans (a learned policy's identity); {} for none.

        The experiments' job cache records it with each result and reruns a cached job when it
        changed (harvestplan.experiments.jobs).
        """
        return {}

    @abstractmethod
    def solve(self, robot: Robot, scene: Scene, *, seed: int = 0, stop: StoppingCriterion | None = None) -> PlanResult:
        """Plan for ``scene`` on ``robot`` and report the simulated outcome.

        Args:
            robot: Robot description.
            scene: The true scene (offline planners see only ``scene.public()``).
            seed: Seed of every random choice.
            stop: Stopping rule of a search (a fresh one per call); None: the planner's default.
        """


class OfflinePlanner(Planner):
    """A planner that computes a whole plan up front from the public scene."""

    @abstractmethod
    def plan(self, robot: Robot, scene: Scene, rng: np.random.Generator,
             stop: StoppingCriterion | None) -> tuple[Plan, dict[str, Any]]:
        """Return a plan for the public ``scene`` and an info dict (may hold ``lower_bound_s``)."""

    def solve(self, robot: Robot, scene: Scene, *, seed: int = 0, stop: StoppingCriterion | None = None) -> PlanResult:
        seed, _ = check_solve_args(robot, scene, seed, None)
        rng = np.random.default_rng(seed)
        self.warm_up()
        t0 = time.perf_counter()
        plan, info = self.plan(robot, scene.public(), rng, stop)
        calc = time.perf_counter() - t0
        result = execute_plan(robot, scene, plan).with_planning_time(calc)
        lb = info.pop("lower_bound_s", None)
        return PlanResult(self.name, result, realised_plan(result, robot), lb, info)


class OnlinePlanner(Planner):
    """A planner that decides whenever a group waits (a policy over the simulator's state)."""

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator) -> None:  # noqa: B027
        """Called once before the run (precompute from the public scene here)."""

    def prepare(self, robot: Robot) -> None:  # noqa: B027
        """Called once when an online session starts, before any fruit is known: per-robot setup that does not
        depend on the scene (building a network's runner, say), so that the first decision does not pay for it.
        Must not change any decision and must not draw random numbers; :meth:`begin` still runs before the first."""

    @abstractmethod
    def decide(self, sim: Simulator, public_scene: Scene, rng: np.random.Generator) -> tuple[int, int]:
        """Return ``(fruit_id, arm_local)`` for ``sim.deciding_group``.

        Use ``public_scene.positions_m`` (what the robot sees), not ``sim.scene``.
        """

    def solve(self, robot: Robot, scene: Scene, *, seed: int = 0, stop: StoppingCriterion | None = None) -> PlanResult:
        check_solve_args(robot, scene, seed, None)
        return run_online(self, robot, scene, seed=seed)


def run_online(planner: OnlinePlanner, robot: Robot, scene: Scene, *, seed: int = 0, k_max: int | None = None,
               sim: Simulator | None = None, yield_on_pass: bool = False) -> PlanResult:
    """Drive the simulator with an online planner to the end; time only the decisions.

    Args:
        planner: Decides whenever a group waits.
        robot: Robot description.
        scene: The true scene (the planner sees ``scene.public()``).
        seed: Seed of the planner's random choices.
        k_max: Step limit of the simulator made here (ignored when ``sim`` is given).
        sim: Run this simulator (built on ``robot`` and ``scene``) instead of a new one.
        yield_on_pass: After a decision the simulator cannot carry out (a pass), the group
            waits for its next event (:meth:`Simulator.yield_turn`) instead of deciding again
            at once: continuous platform motion, where a fruit may not be trackable yet.
    """
    seed, _ = check_solve_args(robot, scene, seed, None)
    rng = np.random.default_rng(seed)
    planner.warm_up()
    public = scene.public()
    sim = Simulator(robot, scene, k_max=k_max) if sim is None else sim
    calc = 0.0
    t0 = time.perf_counter()
    planner.begin(robot, public, rng)
    calc += time.perf_counter() - t0
    while not sim.done:
        t0 = time.perf_counter()
        fruit, arm_local = planner.decide(sim, public, rng)
        calc += time.perf_counter() - t0
        if sim.decide(int(fruit), int(arm_local)).passed and yield_on_pass and not sim.done:
            sim.yield_turn()
    result = sim.result().with_planning_time(calc)
    return PlanResult(planner.name, result, realised_plan(result, robot))


def check_solve_args(robot: Robot, scene: Scene, seed: object, time_budget_s: object) -> tuple[int, float | None]:
    """The arguments of ``Planner.solve``: a Robot, a Scene, a seed and a budget; returns ``(seed, budget)``."""
    if not isinstance(robot, Robot):
        raise BadOptionError(f"solve() needs a Robot, got {type(robot).__name__}; use harvestplan.robot.io.load_robot()")
    if not isinstance(scene, Scene):
        raise BadOptionError(f"solve() needs a Scene, got {type(scene).__name__}; use harvestplan.scene.io.load_scene()")
    if scene.num_fruits > MAX_SCENE_FRUITS:
        raise BadOptionError(f"scene has {scene.num_fruits} fruits, more than the limit of {MAX_SCENE_FRUITS}; split it")
    return check_seed(seed), check_budget(time_budget_s)  # type: ignore[arg-type]


@register_warm_up
def _warm_up_simulator(robot: Robot, scene: Scene) -> None:
    """Compile the simulator's kernels: an online run (``decide``) and its plan executed offline."""
    sim = Simulator(robot, scene)
    while not sim.done:
        fruit, arm_local = np.argwhere(sim.available_mask())[0]
        sim.decide(int(fruit), int(arm_local))
    execute_plan(robot, scene, realised_plan(sim.result(), robot))
