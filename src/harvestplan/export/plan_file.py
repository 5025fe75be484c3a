"""The plan file a controller replays: a documented JSON format (``harvestplan-plan/2``).

The paper replayed its simulated trajectories on the real robot (Sec. 4.2.3); this file is
what a team does that with. It holds:

* ``queues``: per group, the ordered picks ``{"fruit_id", "arm_id"}`` — the plan itself.
  :func:`read_plan` returns it, and simulating it again reproduces the same trace
  (``harvestplan simulate`` refuses a file where it does not, see ``export/plan_check.py``).
* ``motion``: how to move between targets: ``profile`` (``trapezoid-rest-to-rest``: every
  move starts and ends at rest, accelerates at ``a_max``, cruises at most at ``v_max``), the
  axis limits ``axes.{x,y,z}.{v_max_mps, a_max_mps2}``, ``interpolation`` (``linear``: the rule
  for joining waypoints), ``waypoint_max_gap_s``, ``linear_replay_max_error_m``, the safety
  distances and every arm's reach and beam, so the file alone can be checked.
* ``arms``: per arm, its ready pose ``home_m``, every pick (attempt) with its fruit position
  and its own stage boundaries (wait/approach/extend/grasp/retract/place, seconds from the
  start), the exact axis ``moves`` (axis, start, duration, from, to; the beam's z moves are
  listed under each of its arms), and ``waypoints``: timed joint targets as columns
  ``t_s, x_m, y_m, z_m`` on one time grid shared by all arms (every instant a move starts or
  ends, and samples at most ``waypoint_max_gap_s`` apart while any axis moves). Joining them
  with straight lines keeps every safety distance; running the moves with the profile is
  exact. :mod:`harvestplan.export.replay` is the reference replayer for both.
* ``robot`` / ``scene``: names and SHA-256 fingerprints (for the scene: of the observed
  positions, ``sha256``, and of the hidden facts the run depended on, ``truth_sha256``), so a plan is not replayed on the wrong
  robot or scene by mistake; ``metrics``: the simulated outcome; ``planner`` and ``seed``.

Format 1 files (sparse waypoints, no ``motion``) are still read for their queues; their
waypoints are not safe for linear replay. Times are seconds, lengths metres, base frame as in
docs/model.md.
"""

from __future__ import annotations

import hashlib
import json
import logging
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.errors import PlanError
from harvestplan.export.replay import INTERPOLATION, PROFILE, WAYPOINT_MAX_GAP_S, profile_positions, waypoint_grid
from harvestplan.robot.description import Robot
from harvestplan.robot.io import robot_to_dict
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.plan import Plan
from harvestplan.util.files import atomic_write_text
from harvestplan.util.json_layout import dumps_layout
from harvestplan.util.validate import loads_json_bounded, read_text_bounded

log = logging.getLogger(__name__)

PLAN_FORMAT = "harvestplan-plan/2"
PLAN_FORMAT_V1 = "harvestplan-plan/1"
READABLE_FORMATS = (PLAN_FORMAT, PLAN_FORMAT_V1)


def robot_fingerprint(robot: Robot) -> str:
    """SHA-256 of the robot description's canonical JSON."""
    return hashlib.sha256(json.dumps(robot_to_dict(robot), sort_keys=True).encode()).hexdigest()


def scene_fingerprint(scene: Scene) -> str:
    """SHA-256 of the observed fruit positions (what a planner planned on)."""
    return hashlib.sha256(np.ascontiguousarray(scene.observed_m, dtype=np.float64).tobytes()).hexdigest()


def scene_truth_fingerprint(scene: Scene) -> str:
    """SHA-256 of what the simulator knows beyond the observed positions: true positions, attempts
    needed, drops and detection times (a dynamic scene's hidden facts)."""
    h = hashlib.sha256()
    for a in (scene.positions_m, scene.attempts_needed, scene.drop_attempt, scene.appear_time_s):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _attempt_stages(result: SimResult) -> list[list[dict[str, Any]]]:
    """Each attempt's own stages, in ``trace.attempts`` order.

    The simulator records an attempt's segments together ([wait], approach ... place), so the
    stages of the k-th attempt of an arm are the k-th run of its non-avoid segments ending in
    ``place`` (a retry of the same fruit never lends its approach to the attempt before it).
    """
    tr = result.trace
    assert tr is not None
    runs: dict[int, list[list[dict[str, Any]]]] = {}
    cur: dict[int, list[dict[str, Any]]] = {}
    for s in tr.segments:
        if s.kind == "avoid":
            continue
        cur.setdefault(s.arm_id, []).append(
            {"stage": s.kind, "start_s": s.start_s, "end_s": s.end_s, **({"cause": s.cause} if s.cause else {})})
        if s.kind == "place":
            runs.setdefault(s.arm_id, []).append(cur.pop(s.arm_id))
    seen: dict[int, int] = {}
    out = []
    for at in tr.attempts:
        k = seen.get(at.arm_id, 0)
        seen[at.arm_id] = k + 1
        out.append(runs[at.arm_id][k])
    return out


def _arm_moves(result: SimResult, robot: Robot, arm_id: int) -> list[dict[str, Any]]:
    tr = result.trace
    assert tr is not None
    g = int(robot.arm_group[arm_id])
    return [
        {"axis": m.axis, "start_s": m.start_s, "duration_s": m.duration_s, "from_m": m.from_m, "to_m": m.to_m}
        for m in sorted(tr.moves, key=lambda m: (m.start_s, m.axis))
        if (m.axis in "xy" and m.entity == arm_id) or (m.axis == "z" and m.entity == g)
    ]


def _arm_section(result: SimResult, robot: Robot, scene: Scene, arm_id: int, moves: list[dict[str, Any]],
                 stages: list[list[dict[str, Any]]], grid: np.ndarray) -> dict[str, Any]:
    tr = result.trace
    assert tr is not None
    g = int(robot.arm_group[arm_id])
    picks = [
        {"fruit_id": at.fruit_id, "attempt": at.attempt_no, "success": at.success, "dropped": at.dropped,
         "fruit_m": [float(v) for v in scene.positions_m[at.fruit_id]], "stages": st}
        for at, st in sorted(((a, st) for a, st in zip(tr.attempts, stages) if a.arm_id == arm_id), key=lambda p: p[0].start_s)
    ]
    home = [float(robot.arms[arm_id].home_x), 0.0, float(robot.groups[g].home_z)]
    content = {"motion": motion_section(robot), "arms": [{"home_m": home, "moves": moves}]}
    ee = profile_positions(content, 0, grid)
    avoid = [{"start_s": s.start_s, "end_s": s.end_s, "by": s.cause} for s in tr.arm_segments(arm_id) if s.kind == "avoid"]
    return {"arm_id": arm_id, "name": robot.arms[arm_id].name, "group": robot.groups[g].name, "home_m": home,
            "picks": picks, "avoidance": avoid, "moves": moves,
            "waypoints": {"t_s": grid.tolist(), **{k: np.round(ee[:, i], 9).tolist() for i, k in enumerate(("x_m", "y_m", "z_m"))}}}


def motion_section(robot: Robot) -> dict[str, Any]:
    """The ``motion`` section: profile, interpolation rule, axis limits, safety distances, reach."""
    axes = {ax: {"v_max_mps": getattr(robot, f"axis_{ax}").v_max_mps, "a_max_mps2": getattr(robot, f"axis_{ax}").a_max_mps2}
            for ax in "xyz"}
    err = max(a["a_max_mps2"] for a in axes.values()) * WAYPOINT_MAX_GAP_S**2 / 8.0
    offs = robot.group_arm_offsets
    return {
        "profile": PROFILE, "interpolation": INTERPOLATION, "axes": axes,
        "waypoint_max_gap_s": WAYPOINT_MAX_GAP_S, "linear_replay_max_error_m": err,
        "safety": {"d_x_m": robot.d_x_m, "d_z_m": robot.d_z_m},
        "groups": [{"name": g.name, "arm_ids": list(range(int(offs[i]), int(offs[i + 1])))} for i, g in enumerate(robot.groups)],
        "arms": [{"x_m": [a.x_min_m, a.x_max_m], "y_m": [0.0, robot.y_max_m],
                  "z_m": [robot.groups[int(robot.arm_group[i])].z_min_m, robot.groups[int(robot.arm_group[i])].z_max_m]}
                 for i, a in enumerate(robot.arms)],
    }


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
    moves = [_arm_moves(result, robot, a) for a in range(robot.num_arms)]
    grid = waypoint_grid(moves, motion_section(robot)["axes"])
    stages = _attempt_stages(result)
    return {
        "format": PLAN_FORMAT,
        **stamp,
        "planner": planner,
        "seed": int(seed),
        "robot": {"name": robot.name, "sha256": robot_fingerprint(robot)},
        "scene": {"name": scene.name, "num_fruits": scene.num_fruits, "sha256": scene_fingerprint(scene),
                  "truth_sha256": scene_truth_fingerprint(scene)},
        "queues": [[{"fruit_id": f, "arm_id": a} for f, a in q] for q in plan.queues],
        "metrics": metrics,
        "motion": motion_section(robot),
        "arms": [_arm_section(result, robot, scene, a, moves[a], stages, grid) for a in range(robot.num_arms)],
    }


def replayed_result(plan: Plan, result: SimResult, robot: Robot, scene: Scene) -> SimResult:
    """What simulating ``plan`` as a fixed plan gives (the file's promise), keeping the planning time.

    An online or replanning planner's run can differ from re-running its realised plan by a
    hair (a group that waited for an event then decides at once); the file must describe the
    re-simulation, which is what ``harvestplan simulate`` and a controller replay.
    """
    from harvestplan.sim.plan import execute_plan

    again = execute_plan(robot, scene, plan).with_planning_time(result.planning_time_s)
    if again.to_dict() != result.to_dict():
        log.warning("re-simulating the realised plan differs from the planner's run (makespan %.3f s vs %.3f s); "
                    "the plan file records the re-simulation", again.makespan_s, result.makespan_s)
    return again


def write_plan(path: str | Path, plan: Plan, result: SimResult, robot: Robot, scene: Scene, *, planner: str = "",
               seed: int = 0, reproducible: bool = False) -> SimResult:
    """Write the plan file atomically; returns the (re-simulated) result it records.

    The JSON is laid out by :func:`harvestplan.util.json_layout.dumps_layout`: one line per
    pick, move and stage, the waypoint columns wrapped (a third smaller than one value a line,
    and still diffable). ``reproducible``: see :func:`plan_to_dict`.
    """
    result = replayed_result(plan, result, robot, scene)
    content = plan_to_dict(plan, result, robot, scene, planner=planner, seed=seed, reproducible=reproducible)
    atomic_write_text(Path(path), dumps_layout(content))
    return result


def _exact_id(value: object, what: str, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise PlanError(f"{where}: {what} is {value!r}; ids are JSON integers (not 1.7, \"1\" or true)")
    return value


def plan_from_dict(d: object, where: str = "plan") -> Plan:
    """The :class:`Plan` of a plan file's content (format 2 or 1); ids must be exact integers."""
    if not isinstance(d, dict) or not isinstance(d.get("queues"), list):
        raise PlanError(f"{where} is not a {PLAN_FORMAT} file (needs 'format' and 'queues'); write it with `harvestplan plan`")
    if d.get("format") not in READABLE_FORMATS:
        raise PlanError(f"{where} has format {d.get('format')!r}; this harvestplan reads {list(READABLE_FORMATS)}")
    queues = []
    for g, q in enumerate(d["queues"]):
        if not isinstance(q, list):
            raise PlanError(f"{where}: queues[{g}] must be a list of picks")
        entries = []
        for k, e in enumerate(q):
            at = f"{where}: queues[{g}][{k}]"
            if not isinstance(e, dict) or set(e) != {"fruit_id", "arm_id"}:
                raise PlanError(f"{at} is malformed; each entry is {{'fruit_id': int, 'arm_id': int}}")
            entries.append((_exact_id(e["fruit_id"], "fruit_id", at), _exact_id(e["arm_id"], "arm_id", at)))
        queues.append(entries)
    return Plan.from_lists(queues)


def read_plan(path: str | Path) -> tuple[Plan, dict[str, Any]]:
    """Read a plan file; returns the plan and the whole file content (for fingerprints and checks)."""
    p = Path(path)
    text = read_text_bounded(p, "plan file", PlanError)
    d = loads_json_bounded(text, f"plan file {p}", PlanError)
    from harvestplan.schemas import validate

    plan = plan_from_dict(d, p.name)  # the specific messages first, then the whole file against its schema
    if d.get("format") == PLAN_FORMAT:
        validate(d, "plan", f"plan file {p.name}", PlanError)
    return plan, d
