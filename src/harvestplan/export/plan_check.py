"""Check a plan file as a controller would run it (what ``harvestplan simulate`` does first).

:func:`check_plan` re-simulates the file's queues on the given robot and scene and refuses
(:class:`PlanError`, exit 2 in the CLI) anything a controller could not trust:

1. structure: a known format, exact integer ids, only known top-level keys;
2. fingerprints: the robot and scene the plan was made for (``accept_foreign_*`` turns a
   mismatch into a warning, and then the recorded motions and metrics are not compared);
3. every queue entry: the arm is in that group and can reach the fruit;
4. nothing dropped silently: re-simulating the queues attempts every entry, in order (an
   entry for a fruit already picked, or named twice, is refused, not skipped);
5. the recorded ``metrics`` equal the re-simulation's;
6. the ``arms`` section: linear replay of the waypoints keeps reach and the safety distances
   (:mod:`harvestplan.export.replay`, from the file alone), and ``motion``, every pick, stage,
   move and waypoint equal what the simulator commands.
"""

from __future__ import annotations

import math
from typing import Any

from harvestplan.errors import PlanError
from harvestplan.export.plan_file import (
    PLAN_FORMAT,
    PLAN_FORMAT_V1,
    plan_from_dict,
    plan_to_dict,
    robot_fingerprint,
    scene_fingerprint,
    scene_truth_fingerprint,
)
from harvestplan.export.replay import require_replayable
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.plan import Plan, execute_plan

TOP_KEYS = {"format", "created", "planner", "seed", "robot", "scene", "queues", "metrics", "motion", "arms"}
REL_TOL = 1e-9
IGNORED_METRICS = {"planning_time_s"}


def diff(a: Any, b: Any, path: str) -> str | None:
    """The first place where JSON-like ``a`` (the file) differs from ``b`` (expected), or None."""
    if isinstance(b, bool) or isinstance(a, bool):
        return None if a is b else f"{path} is {a!r}, expected {b!r}"
    if isinstance(b, (int, float)):
        if not isinstance(a, (int, float)) or not math.isfinite(float(a)) or abs(float(a) - float(b)) > REL_TOL * (1 + abs(float(b))):
            return f"{path} is {a!r}, expected {b!r}"
        return None
    if isinstance(b, dict):
        if not isinstance(a, dict) or set(a) != set(b):
            keys = set(a) ^ set(b) if isinstance(a, dict) else None
            return f"{path} has other fields than expected ({sorted(keys) if keys else type(a).__name__})"
        for k in b:
            d = diff(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(b, (list, tuple)):
        if not isinstance(a, list) or len(a) != len(b):
            return f"{path} has {len(a) if isinstance(a, list) else type(a).__name__} entries, expected {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = diff(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path} is {a!r}, expected {b!r}"


def _check_header(content: dict[str, Any], robot: Robot, scene: Scene, accept_robot: bool, accept_scene: bool) -> list[str]:
    unknown = set(content) - TOP_KEYS
    if unknown:
        raise PlanError(f"plan file has unknown field(s) {sorted(unknown)}; allowed: {sorted(TOP_KEYS)}")
    if not isinstance(content.get("planner", ""), str):
        raise PlanError("plan file: 'planner' must be a string")
    seed = content.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PlanError(f"plan file: 'seed' is {seed!r}; it must be an integer >= 0")
    warnings = []
    rb, sc = content.get("robot"), content.get("scene")
    if not isinstance(rb, dict) or not isinstance(sc, dict):
        raise PlanError("plan file needs 'robot' and 'scene' objects with their sha256 fingerprints; write it with `harvestplan plan`")
    if rb.get("sha256") != robot_fingerprint(robot):
        msg = f"plan was made for robot {rb.get('name')!r}, not this robot description ({robot.name!r})"
        if not accept_robot:
            raise PlanError(f"{msg}; pass the robot it was made for, or --accept-foreign-robot to re-simulate it anyway")
        warnings.append(msg)
    if sc.get("num_fruits") != scene.num_fruits:
        raise PlanError(f"plan was made for {sc.get('num_fruits')!r} fruits but the scene has {scene.num_fruits}")
    if sc.get("sha256") != scene_fingerprint(scene):
        msg = "plan was made for a scene with other fruit positions"
    elif (content.get("format") == PLAN_FORMAT or "truth_sha256" in sc) and sc.get("truth_sha256") != scene_truth_fingerprint(scene):
        msg = ("plan was made on these fruit positions but with other hidden facts (attempts needed, drops, detection "
               "times: a dynamic scene)")
    else:
        msg = ""
    if msg:
        if not accept_scene:
            raise PlanError(f"{msg}; pass the scene file it was made on (demo writes it beside the plan), or "
                            "--accept-foreign-scene to re-simulate it anyway")
        warnings.append(msg)
    return warnings


def _check_entries(plan: Plan, robot: Robot, scene: Scene) -> None:
    plan.validate(robot, scene.num_fruits)
    reach = robot.reach_matrix(scene.positions_m)
    for g, q in enumerate(plan.queues):
        for k, (f, a) in enumerate(q):
            if not reach[f, a]:
                raise PlanError(f"queues[{g}][{k}]: arm {a} ({robot.arms[a].name}) cannot reach fruit {f} "
                                f"at {[round(float(v), 4) for v in scene.positions_m[f]]}; give the pick to an arm that can")


def _check_all_executed(plan: Plan, res: SimResult, robot: Robot) -> None:
    assert res.trace is not None
    done: list[list[tuple[int, int]]] = [[] for _ in range(robot.num_groups)]
    for at in sorted(res.trace.attempts, key=lambda a: (a.decided_s, a.start_s)):  # decision order, as planners.base
        done[int(robot.arm_group[at.arm_id])].append((at.fruit_id, at.arm_id))
    for g, (want, got) in enumerate(zip(plan.queues, done)):
        for k, entry in enumerate(want):
            if k >= len(got) or got[k] != entry:
                raise PlanError(f"queues[{g}][{k}] (fruit {entry[0]}, arm {entry[1]}) is never executed: the fruit is "
                                "already picked, named twice, or not available then; remove the entry")


def check_plan(content: dict[str, Any], robot: Robot, scene: Scene, *, accept_foreign_robot: bool = False,
               accept_foreign_scene: bool = False) -> tuple[Plan, SimResult, list[str]]:
    """Check a plan file's content against ``robot`` and ``scene``; returns ``(plan, re-simulation, warnings)``.

    Raises:
        PlanError: naming the first problem found (see the module docstring).
    """
    plan = plan_from_dict(content, "plan file")
    warnings = _check_header(content, robot, scene, accept_foreign_robot, accept_foreign_scene)
    _check_entries(plan, robot, scene)
    res = execute_plan(robot, scene, plan)
    if res.truncated:
        raise PlanError(f"re-simulating the plan hit the step limit ({res.steps} steps); the plan is too long for the scene")
    _check_all_executed(plan, res, robot)
    if warnings:
        warnings.append("the plan's recorded motions and metrics were not compared; the metrics shown are the re-simulation's")
        return plan, res, warnings
    expected = plan_to_dict(plan, res, robot, scene, planner=str(content.get("planner", "")), seed=int(content.get("seed", 0)))
    metrics = content.get("metrics")
    if not isinstance(metrics, dict):
        raise PlanError("plan file has no 'metrics' object; write it with `harvestplan plan`")
    want = {k: v for k, v in expected["metrics"].items() if k not in IGNORED_METRICS}
    d = diff({k: v for k, v in metrics.items() if k not in IGNORED_METRICS}, want, "metrics")
    if d:
        raise PlanError(f"the plan's recorded metrics differ from the re-simulation: {d}")
    if content["format"] == PLAN_FORMAT_V1:
        warnings.append(f"{PLAN_FORMAT_V1} file: its timed waypoints are sparse (unsafe for linear replay) and were not "
                        "checked; re-export it with `harvestplan simulate --out`")
        return plan, res, warnings
    assert content["format"] == PLAN_FORMAT
    for key in ("motion", "arms"):
        if not isinstance(content.get(key), (dict, list)):
            raise PlanError(f"plan file has no '{key}' section; write it with `harvestplan plan`")
    d = diff(content["motion"], expected["motion"], "motion")
    if d:
        raise PlanError(f"the plan's motion section does not fit this robot: {d}")
    _shape_ok(content)
    require_replayable(content)
    d = diff(content["arms"], expected["arms"], "arms")
    if d:
        raise PlanError(f"the plan's timed targets differ from what the simulator commands: {d}")
    return plan, res, warnings


def _shape_ok(content: dict[str, Any]) -> None:
    """Enough shape for the replay check to run without raising anything but PlanError."""
    arms = content["arms"]
    if not isinstance(arms, list) or len(arms) != len(content["motion"]["arms"]):
        raise PlanError("plan file: 'arms' must list every arm of the robot")
    for i, a in enumerate(arms):
        wp = a.get("waypoints") if isinstance(a, dict) else None
        cols: list[Any] = [wp.get(k) for k in ("t_s", "x_m", "y_m", "z_m")] if isinstance(wp, dict) else []
        if len(cols) != 4 or not all(isinstance(c, list) and c and len(c) == len(cols[0]) for c in cols) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for c in cols for v in c):
            raise PlanError(f"plan file: arms[{i}].waypoints must hold equal-length lists t_s, x_m, y_m, z_m of numbers")
        t = cols[0]
        if any(b < a for a, b in zip(t, t[1:])):
            raise PlanError(f"plan file: arms[{i}].waypoints.t_s is not sorted in time")
