"""The plan file a controller replays: a documented JSON format (``harvestplan-plan/1``).

The paper replayed its simulated trajectories on the real robot (Sec. 4.2.3); this file is
what a team does that with. It holds:

* ``queues``: per group, the ordered picks ``{"fruit_id", "arm_id"}`` — the plan itself.
  :func:`read_plan` returns it, and simulating it again reproduces the same trace.
* ``arms``: per arm, every pick with its fruit position and stage boundaries
  (wait/approach/extend/grasp/retract/place, times in seconds from the start), the exact
  axis ``moves`` (rest-to-rest trapezoidal moves: axis, start, duration, from, to; the beam's
  z moves are listed under each of its arms), and ``waypoints``: timed joint targets
  ``(t_s, x_m, y_m, z_m)`` at every instant a motion starts or ends.
* ``robot`` / ``scene``: names and SHA-256 fingerprints, so a plan is not replayed on the wrong
  robot or scene by mistake; ``metrics``: the simulated outcome; ``planner`` and ``seed``.

Times are seconds, lengths metres, base frame as in docs/model.md.
"""

from __future__ import annotations

import hashlib
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.errors import PlanError
from harvestplan.robot.description import Robot
from harvestplan.robot.io import robot_to_dict
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.plan import Plan
from harvestplan.util.files import atomic_write_text

PLAN_FORMAT = "harvestplan-plan/1"


def robot_fingerprint(robot: Robot) -> str:
    """SHA-256 of the robot description's canonical JSON."""
    return hashlib.sha256(json.dumps(robot_to_dict(robot), sort_keys=True).encode()).hexdigest()


def scene_fingerprint(scene: Scene) -> str:
    """SHA-256 of the observed fruit positions (what a planner planned on)."""
    return hashlib.sha256(np.ascontiguousarray(scene.observed_m, dtype=np.float64).tobytes()).hexdigest()


def _arm_section(result: SimResult, robot: Robot, scene: Scene, arm_id: int) -> dict[str, Any]:
    tr = result.trace
    assert tr is not None
    g = int(robot.arm_group[arm_id])
    segs = [s for s in tr.arm_segments(arm_id)]
    picks = []
    for at in sorted((a for a in tr.attempts if a.arm_id == arm_id), key=lambda a: a.start_s):
        stages = [
            {"stage": s.kind, "start_s": s.start_s, "end_s": s.end_s, **({"cause": s.cause} if s.cause else {})}
            for s in segs
            if s.fruit_id == at.fruit_id and s.kind != "avoid" and at.start_s - at.wait_s - 1e-9 <= s.start_s <= at.place_end_s
        ]
        picks.append({
            "fruit_id": at.fruit_id, "attempt": at.attempt_no, "success": at.success, "dropped": at.dropped,
            "fruit_m": [float(v) for v in scene.positions_m[at.fruit_id]], "stages": stages,
        })
    moves: list[dict[str, Any]] = [
        {"axis": m.axis, "start_s": m.start_s, "duration_s": m.duration_s, "from_m": m.from_m, "to_m": m.to_m}
        for m in sorted(tr.moves, key=lambda m: m.start_s)
        if (m.axis in "xy" and m.entity == arm_id) or (m.axis == "z" and m.entity == g)
    ]
    times = sorted({0.0, *(m["start_s"] for m in moves), *(m["start_s"] + m["duration_s"] for m in moves)})
    ee = tr.ee_position(arm_id, np.array(times))
    waypoints = [{"t_s": t, "x_m": float(p[0]), "y_m": float(p[1]), "z_m": float(p[2])} for t, p in zip(times, ee)]
    avoid = [{"start_s": s.start_s, "end_s": s.end_s, "by": s.cause} for s in segs if s.kind == "avoid"]
    return {"arm_id": arm_id, "name": robot.arms[arm_id].name, "group": robot.groups[g].name,
            "picks": picks, "avoidance": avoid, "moves": moves, "waypoints": waypoints}


def plan_to_dict(plan: Plan, result: SimResult, robot: Robot, scene: Scene, *, planner: str = "", seed: int = 0,
                 reproducible: bool = False) -> dict[str, Any]:
    """The plan file's content (see module docstring); ``result`` must carry a trace.

    ``reproducible=True`` leaves out what depends on the clock (the creation time and the
    planner's calculation time), so the same plan always gives the same bytes.
    """
    if result.trace is None:
        raise PlanError("exporting a plan needs the simulated trace; run with record_trace=True")
    metrics = result.to_dict()
    if reproducible:
        metrics.pop("planning_time_s", None)
    stamp = {} if reproducible else {"created": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    return {
        "format": PLAN_FORMAT,
        **stamp,
        "planner": planner,
        "seed": int(seed),
        "robot": {"name": robot.name, "sha256": robot_fingerprint(robot)},
        "scene": {"name": scene.name, "num_fruits": scene.num_fruits, "sha256": scene_fingerprint(scene)},
        "queues": [[{"fruit_id": f, "arm_id": a} for f, a in q] for q in plan.queues],
        "metrics": metrics,
        "arms": [_arm_section(result, robot, scene, a) for a in range(robot.num_arms)],
    }


def write_plan(path: str | Path, plan: Plan, result: SimResult, robot: Robot, scene: Scene, *, planner: str = "",
               seed: int = 0, reproducible: bool = False) -> None:
    """Write the plan file atomically (``reproducible``: see :func:`plan_to_dict`)."""
    content = plan_to_dict(plan, result, robot, scene, planner=planner, seed=seed, reproducible=reproducible)
    atomic_write_text(Path(path), json.dumps(content, indent=1))


def plan_from_dict(d: object, where: str = "plan") -> Plan:
    """The :class:`Plan` of a plan file's content."""
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT or not isinstance(d.get("queues"), list):
        raise PlanError(f"{where} is not a {PLAN_FORMAT} file (needs 'format' and 'queues'); write it with `harvestplan plan`")
    try:
        return Plan.from_lists([[(int(e["fruit_id"]), int(e["arm_id"])) for e in q] for q in d["queues"]])
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanError(f"{where}: malformed queue entry ({exc}); each entry is {{'fruit_id': int, 'arm_id': int}}") from None


def read_plan(path: str | Path) -> tuple[Plan, dict[str, Any]]:
    """Read a plan file; returns the plan and the whole file content (for fingerprints)."""
    p = Path(path)
    if not p.is_file():
        raise PlanError(f"plan file {p} not found")
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PlanError(f"plan file {p} is not valid JSON: {exc}") from None
    from harvestplan.schemas import check_format, validate

    check_format(d, PLAN_FORMAT, f"plan file {p.name}", PlanError)
    plan = plan_from_dict(d, p.name)  # the specific messages first, then the whole file against its schema
    validate(d, "plan", f"plan file {p.name}", PlanError)
    return plan, d


def check_fits(content: dict[str, Any], robot: Robot, scene: Scene) -> list[str]:
    """Warnings when a plan file was made for another robot or scene (empty when it fits)."""
    warnings = []
    if content.get("robot", {}).get("sha256") not in (None, robot_fingerprint(robot)):
        warnings.append(f"plan was made for robot {content['robot'].get('name')!r}, not this robot description")
    sc = content.get("scene", {})
    if sc.get("num_fruits") not in (None, scene.num_fruits):
        raise PlanError(f"plan was made for {sc.get('num_fruits')} fruits but the scene has {scene.num_fruits}")
    if sc.get("sha256") not in (None, scene_fingerprint(scene)):
        warnings.append("plan was made for a scene with other fruit positions")
    return warnings
