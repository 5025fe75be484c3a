"""The one call a script needs: ``solve(robot, scene, planner=..., seed=...) -> Solution``.

    import harvestplan as hp

    robot = hp.load_robot("paper")                   # or a TOML file
    scene = hp.load_scene("my_scene.csv")            # or hp.make_scene(robot, 40, seed=0)
    sol = hp.solve(robot, scene, planner="tao-ga", seed=0, population=80)
    print(sol.summary())
    sol.save("plan.json")                            # the plan file a controller replays

Planner options are keyword arguments, checked against the planner's parameters
(:mod:`harvestplan.planners.options`); ``stop`` is a stopping rule for search planners that
take one, passed through unchanged.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import PlanResult
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.plan import Plan

RESULT_SCHEMA = "harvestplan.plan-result/1"


@dataclass(frozen=True)
class Solution:
    """A planner's plan for one robot and scene, with its simulated outcome.

    Attributes:
        planner: Registry name of the planner.
        robot: The robot planned for.
        scene: The (true) scene the plan was simulated on.
        seed: The planner's seed.
        plan: The realised plan (per group, the ``(fruit_id, arm_id)`` picks attempted, in order).
        result: Simulated metrics, with the trace (``result.trace``).
        lower_bound_s: A proven makespan lower bound, when the planner computes one.
        options: The planner options used.
        info: Planner-specific extras (iterations, solver status, ...).
    """

    planner: str
    robot: Robot
    scene: Scene
    seed: int
    plan: Plan
    result: SimResult
    lower_bound_s: float | None = None
    options: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def makespan_s(self) -> float:
        """End of the last placement (s)."""
        return self.result.makespan_s

    def metrics(self) -> dict[str, Any]:
        """Every metric of the run as a JSON-ready dict (MODEL.md sec. 7)."""
        return self.result.to_dict()

    def summary(self) -> str:
        """A few human-readable lines (what ``harvestplan plan`` prints)."""
        return self.result.summary()

    def to_dict(self) -> dict[str, Any]:
        """The ``harvestplan.plan-result/1`` record (what ``harvestplan plan --json`` prints)."""
        return {"schema": RESULT_SCHEMA, "planner": self.planner, "seed": self.seed, "robot": self.robot.name,
                "scene": self.scene.name, "num_fruits": self.scene.num_fruits, "options": dict(self.options),
                "lower_bound_s": self.lower_bound_s, **self.quality(), "metrics": self.metrics()}

    def quality(self) -> dict[str, Any]:
        """How far from optimal: ``proven_bound_s`` (the planner's bound, else the analytic one; None
        for dynamic scenes), ``gap`` (makespan / bound - 1) and ``optimum_s`` (when ``exact`` proved it)."""
        from harvestplan.planners.quality import quality_of

        q = quality_of(self.result.makespan_s, self.lower_bound_s, self.info, self.robot, self.scene)
        return {"proven_bound_s": q["lower_bound_s"], "gap": q["gap"], "optimum_s": q["optimum_s"]}

    def save(self, path: str | Path, *, reproducible: bool = False) -> Path:
        """Write the plan file (``harvestplan-plan/1``, atomically); returns its path.

        ``reproducible``: leave out the clock readings (creation and calculation time), so the
        same plan gives the same bytes (see :func:`harvestplan.export.plan_file.plan_to_dict`).
        """
        from harvestplan.export.plan_file import write_plan

        p = Path(path)
        write_plan(p, self.plan, self.result, self.robot, self.scene, planner=self.planner, seed=self.seed,
                   reproducible=reproducible)
        return p

    def plot_gantt(self, path: str | Path | None = None, title: str = "") -> Any:
        """Gantt chart of the arms (:func:`harvestplan.plotting.gantt.plot_gantt`); returns the figure."""
        from harvestplan.plotting.gantt import plot_gantt

        return plot_gantt(self.result, self.robot, path, title=title)

    def plot_paths(self, path: str | Path | None = None, title: str = "") -> Any:
        """End-effector paths (:func:`harvestplan.plotting.paths.plot_paths`); returns the figure."""
        from harvestplan.plotting.paths import plot_paths

        return plot_paths(self.result, self.robot, self.scene, path, title=title)


def _as_robot(robot: Robot | str | Path) -> Robot:
    if isinstance(robot, Robot):
        return robot
    from harvestplan.robot.io import load_robot

    return load_robot(robot)


def _as_scene(scene: Scene | str | Path) -> Scene:
    if isinstance(scene, Scene):
        return scene
    from harvestplan.scene.io import load_scene

    return load_scene(scene)


def solve(robot: Robot | str | Path, scene: Scene | str | Path, planner: str = "greedy", *, seed: int = 0,
          time_limit_s: float | None = None, stop: Any = None, **options: Any) -> Solution:
    """Plan ``scene`` for ``robot`` with a registered planner and simulate the plan.

    Args:
        robot: A :class:`Robot`, a built-in name (``"paper"``, ``"apple12"``) or a TOML file.
        scene: A :class:`Scene` or a scene file (``.csv``/``.json``).
        planner: Registry name (``harvestplan.available_planners()``).
        seed: Seed of every random choice the planner makes (same seed, same plan).
        time_limit_s: Wall-clock limit of search planners: ``MaxRuntime(time_limit_s)``, combined
            with ``stop`` (whichever comes first); None: only ``stop``.
        stop: A stopping rule (:mod:`harvestplan.planners.stop`) for the planners that search;
            None: the planner's default. Iteration and evaluation stops are reproducible.
        **options: The planner's options (e.g. ``population=80`` for ``tao-ga``).

    Returns:
        The :class:`Solution`.

    Raises:
        HarvestPlanError: unknown planner or option, a stopping rule for a planner without one,
            bad robot or scene; :class:`~harvestplan.errors.MissingExtraError` when the planner's
            extra (``cpsat``, ``rl``) is not installed.
    """
    from harvestplan.planners.registry import get_planner, planner_info

    rb, sc = _as_robot(robot), _as_scene(scene)
    if time_limit_s is not None:
        from harvestplan.planners.stop import MaxRuntime, MultipleCriteria

        limit = MaxRuntime(time_limit_s)
        stop = limit if stop is None else MultipleCriteria([stop, limit])
    build = dict(options)
    solve_kw: dict[str, Any] = {}
    if stop is not None:
        if "stop" in planner_info(planner).options():
            build["stop"] = stop
        else:
            solve_kw["stop"] = stop
    pl = get_planner(planner, **build)
    if solve_kw and "stop" not in inspect.signature(pl.solve).parameters:
        raise HarvestPlanError(f"planner {planner!r} takes no stopping rule; drop stop= or use a search planner "
                               "(see harvestplan.available_planners())")
    out: PlanResult = pl.solve(rb, sc, seed=seed, **solve_kw)
    return Solution(planner, rb, sc, int(seed), out.plan, out.result, out.lower_bound_s, dict(options), dict(out.info))


def simulate(robot: Robot | str | Path, scene: Scene | str | Path, plan: Plan | str | Path) -> SimResult:
    """Execute a :class:`Plan` (or a plan file) on the true scene and return its metrics and trace."""
    from harvestplan.sim.plan import execute_plan

    rb, sc = _as_robot(robot), _as_scene(scene)
    if not isinstance(plan, Plan):
        from harvestplan.export.plan_file import read_plan

        plan, _ = read_plan(plan)
    return execute_plan(rb, sc, plan)


def make_scene(robot: Robot | str | Path, num_fruits: int, *, seed: int = 0, kind: str = "uniform",
               p_two_attempts: float = 0.0) -> Scene:
    """A generated scene of family ``kind`` (``"uniform"``, ``"clustered"``, ...; harvestplan.scene.families).

    With ``p_two_attempts > 0`` each fruit needs two attempts with that probability (the paper's
    dynamic scene, Sec. 4.2.2; hidden from planners). Same seed, same scene (the CLI's
    ``harvestplan scene`` draws the same).
    """
    from harvestplan import seeds
    from harvestplan.scene import generators

    rb = _as_robot(robot)
    sc = generators.make_scene(rb, num_fruits, seeds.layout_rng(seed), kind)
    return generators.with_retries(sc, seeds.retries_rng(seed), p_two_attempts) if p_two_attempts else sc
