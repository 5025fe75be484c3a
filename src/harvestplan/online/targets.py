"""Assignments and their timed targets, in the plan file's waypoint form.

A pick's motions (the arm's x and y, its beam's z) and the avoidance moves it causes
(siblings pushed along x, neighbouring beams pushed along z) become, for every arm that
moves, timed joint targets ``(t_s, x_m, y_m, z_m)`` at each instant a motion starts or ends
(the ``waypoints`` of :mod:`harvestplan.export.plan_file`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harvestplan.robot.kinematics import axis_progress
from harvestplan.sim.trace import Move, Trace


@dataclass(frozen=True)
class Waypoint:
    """A timed joint target of one arm's end effector (base frame, seconds from the session start)."""

    t_s: float
    x_m: float
    y_m: float
    z_m: float

    def to_dict(self) -> dict[str, float]:
        """The plan file's form ``{"t_s", "x_m", "y_m", "z_m"}``."""
        return {"t_s": self.t_s, "x_m": self.x_m, "y_m": self.y_m, "z_m": self.z_m}


@dataclass(frozen=True)
class ArmTargets:
    """Every timed target of one arm for one assignment."""

    arm_id: int
    waypoints: tuple[Waypoint, ...]


@dataclass(frozen=True)
class Assignment:
    """The answer to a waiting group: a pick, or ``wait`` (ask again after the next event).

    Attributes:
        kind: ``"pick"`` or ``"wait"``.
        group: The group that asked.
        fruit_id: Session fruit id (-1 for ``wait``).
        arm_id: Global arm id (-1 for ``wait``).
        decided_s: When the group asked (the robot's clock).
        start_s, grasp_end_s, place_end_s: Predicted stage boundaries of the pick.
        targets: Timed targets of every arm that moves (the picking arm first).
    """

    kind: str
    group: int
    fruit_id: int = -1
    arm_id: int = -1
    decided_s: float = 0.0
    start_s: float = 0.0
    grasp_end_s: float = 0.0
    place_end_s: float = 0.0
    targets: tuple[ArmTargets, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (the plan file's waypoint dicts)."""
        return {"kind": self.kind, "group": self.group, "fruit_id": self.fruit_id, "arm_id": self.arm_id,
                "decided_s": self.decided_s, "start_s": self.start_s, "grasp_end_s": self.grasp_end_s,
                "place_end_s": self.place_end_s,
                "targets": [{"arm_id": t.arm_id, "waypoints": [w.to_dict() for w in t.waypoints]} for t in self.targets]}


def _axis_at(moves: list[Move], base_m: float, t: float, v: float, a: float) -> float:
    p = base_m
    for m in moves:
        if t >= m.start_s:
            sign = 1.0 if m.to_m >= m.from_m else -1.0
            p = m.from_m + sign * axis_progress(abs(m.to_m - m.from_m), v, a, t - m.start_s)
    return p


def arm_targets(trace: Trace, new_moves: list[Move], arm_id: int, rest_m: np.ndarray) -> ArmTargets:
    """Timed targets of ``arm_id`` over ``new_moves`` (the moves one decision added).

    Args:
        trace: The session's trace (for axis limits and the arm's group).
        new_moves: Moves appended by the decision, in time order.
        arm_id: The arm.
        rest_m: The arm's resting ``(x, y, z)`` before the decision, shape ``[3]``.
    """
    g = trace.arm_group[arm_id]
    per_axis = {
        "x": [m for m in new_moves if m.axis == "x" and m.entity == arm_id],
        "y": [m for m in new_moves if m.axis == "y" and m.entity == arm_id],
        "z": [m for m in new_moves if m.axis == "z" and m.entity == g],
    }
    times = sorted({t for ms in per_axis.values() for m in ms for t in (m.start_s, m.end_s)})
    pts = []
    for t in times:
        xyz = [_axis_at(per_axis[ax], float(rest_m[i]), t, *trace.axis_limits[i]) for i, ax in enumerate("xyz")]
        pts.append(Waypoint(float(t), *xyz))
    return ArmTargets(arm_id, tuple(pts))


def moved_arms(trace: Trace, new_moves: list[Move], arm_id: int) -> list[int]:
    """The picking arm first, then every other arm a new move touches (x of an arm, z of its beam)."""
    out = [arm_id]
    for a in range(trace.num_arms):
        if a != arm_id and any((m.axis in "xy" and m.entity == a) or (m.axis == "z" and m.entity == trace.arm_group[a])
                               for m in new_moves):
            out.append(a)
    return out
