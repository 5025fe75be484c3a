"""Between protobuf messages and the library's objects (sessions, assignments, outcomes)."""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np

from harvestplan.errors import SessionError
from harvestplan.online.session import CameraExtrinsics
from harvestplan.online.targets import ArmTargets, Assignment, Waypoint
from harvestplan.service.proto import harvestplan_pb2 as pb

OUTCOME_NAMES = {pb.PICKED: "picked", pb.FAILED: "failed", pb.DROPPED: "dropped"}
OUTCOME_CODES = {v: k for k, v in OUTCOME_NAMES.items()}
_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_ROBOT = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def session_config(req: pb.CreateSessionRequest, default_max_fruits: int, cap_max_fruits: int) -> dict[str, Any]:
    """The JSON config of a new session (what the journal stores), validated."""
    if not _ID.match(req.session_id):
        raise SessionError("session_id must be 1-64 characters of A-Z a-z 0-9 _ . -")
    robot = req.robot or "paper"
    if not _ROBOT.match(robot):
        raise SessionError("robot must be a built-in robot name (paper, apple12)")
    max_fruits = int(req.max_fruits) or min(default_max_fruits, cap_max_fruits)
    if max_fruits > cap_max_fruits:
        raise SessionError(f"max_fruits {max_fruits} is above this server's limit {cap_max_fruits}")
    opts = {}
    for k, v in req.planner_options.items():
        if k in ("policy", "runner"):
            raise SessionError(f"planner option {k!r} is not for clients: the server's policy files are its operator's")
        try:
            opts[k] = json.loads(v)
        except json.JSONDecodeError:
            raise SessionError(f"planner option {k}={v!r} is not JSON (write numbers as 8, strings as \"x\")") from None
    cam = None
    if req.HasField("camera"):
        p, q = req.camera.position, req.camera.orientation
        cam = {"xyzw": [q.x, q.y, q.z, q.w], "t": [p.x, p.y, p.z]}
    return {"robot": robot, "planner": req.planner or "greedy", "seed": int(req.seed), "max_fruits": max_fruits,
            "planner_options": opts, "camera": cam}


def camera_of(config: dict[str, Any]) -> CameraExtrinsics | None:
    """The camera extrinsics of a session config."""
    cam = config.get("camera")
    return None if cam is None else CameraExtrinsics.from_quaternion(tuple(cam["xyzw"]), tuple(cam["t"]))


def assignment_to_pb(a: Assignment) -> pb.Assignment:
    """An :class:`Assignment` as its message.

    Filled in place (``targets.add``, ``waypoints.add``): a third less CPU than building a message per waypoint
    and copying it into the list (docs/benchmarks.md, session 6)."""
    msg = pb.Assignment(kind=pb.PICK if a.kind == "pick" else pb.WAIT, group=a.group, fruit_id=a.fruit_id,
                        arm_id=a.arm_id, decided_s=a.decided_s, start_s=a.start_s, grasp_end_s=a.grasp_end_s,
                        place_end_s=a.place_end_s)
    for t in a.targets:
        add = msg.targets.add(arm_id=t.arm_id).waypoints.add
        for w in t.waypoints:
            add(t_s=w.t_s, x_m=w.x_m, y_m=w.y_m, z_m=w.z_m)
    return msg


def detect_points(req: pb.DetectRequest) -> np.ndarray:
    """The positions of a Detect as an array ``[k, 3]`` (one flat pass over the points)."""
    ps = req.positions
    return np.fromiter([v for p in ps for v in (p.x, p.y, p.z)], np.float64, 3 * len(ps)).reshape(-1, 3)


def assignment_from_pb(msg: pb.Assignment) -> Assignment:
    """The :class:`Assignment` of a message."""
    targets = tuple(ArmTargets(t.arm_id, tuple(Waypoint(w.t_s, w.x_m, w.y_m, w.z_m) for w in t.waypoints))
                    for t in msg.targets)
    return Assignment("pick" if msg.kind == pb.PICK else "wait", msg.group, msg.fruit_id, msg.arm_id, msg.decided_s,
                      msg.start_s, msg.grasp_end_s, msg.place_end_s, targets)
