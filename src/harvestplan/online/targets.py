"""Assignments and their timed targets, in the plan file's waypoint form.

A pick's motions (the arm's x and y, its beam's z) and the avoidance moves it causes
(siblings pushed along x, neighbouring beams pushed along z) become, for every arm that
moves, timed joint targets ``(t_s, x_m, y_m, z_m)`` at each instant a motion starts or ends
(the ``waypoints`` of :mod:`harvestplan.export.plan_file`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from harvestplan.robot.kinematics import axis_progress
from harvestplan.sim.trace import Move, Trace


class Waypoint(NamedTuple):
    """A timed joint target of one arm's end effector (base frame, seconds from the session start).

    A named tuple, not a frozen dataclass: a decision makes a dozen, and building them is on
    the decision's critical path (a frozen dataclass costs several times more to construct).
    """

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


def _axis_samples(moves: list[Move], base_m: float, times_s: list[float], v: float, a: float) -> list[float]:
    """Position of one axis at each of ``times_s`` (sorted), over ``moves`` (sorted by start): the
    latest move started by then sets it (``base_m`` before any). One pass, and the compiled
    profile only for the instants inside a move (most targets are a move's start or end)."""
    out: list[float] = []
    k, cur = 0, None
    for t in times_s:
        while k < len(moves) and t >= moves[k].start_s:
            cur = moves[k]
            k += 1
        if cur is None:
            out.append(base_m)
            continue
        tau = t - cur.start_s
        dist = abs(cur.to_m - cur.from_m)
        sign = 1.0 if cur.to_m >= cur.from_m else -1.0
        prog = 0.0 if tau <= 0.0 else dist if tau >= cur.duration_s else axis_progress(dist, v, a, tau)
        out.append(cur.from_m + sign * prog)
    return out


def _split(trace: Trace, new_moves: list[Move]) -> dict[tuple[int, int], list[Move]]:
    """``new_moves`` by ``(axis index, entity)`` (x and y: an arm id; z: a group id), order kept."""
    by: dict[tuple[int, int], list[Move]] = {}
    for m in new_moves:
        by.setdefault(("xyz".index(m.axis), m.entity), []).append(m)
    return by


def arm_targets(trace: Trace, new_moves: list[Move], arm_id: int, rest_m: np.ndarray,
                by_axis: dict[tuple[int, int], list[Move]] | None = None) -> ArmTargets:
    """Timed targets of ``arm_id`` over ``new_moves`` (the moves one decision added).

    Args:
        trace: The session's trace (for axis limits and the arm's group).
        new_moves: Moves appended by the decision, in time order.
        arm_id: The arm.
        rest_m: The arm's resting ``(x, y, z)`` before the decision, shape ``[3]``.
        by_axis: ``new_moves`` split by :func:`_split` (computed when not given).
    """
    by = _split(trace, new_moves) if by_axis is None else by_axis
    g = trace.arm_group[arm_id]
    per_axis = (by.get((0, arm_id), []), by.get((1, arm_id), []), by.get((2, g), []))
    times = sorted({t for ms in per_axis for m in ms for t in (m.start_s, m.end_s)})
    cols = [_axis_samples(per_axis[i], float(rest_m[i]), times, *trace.axis_limits[i]) for i in range(3)]
    return ArmTargets(arm_id, tuple(Waypoint(float(t), x, y, z) for t, x, y, z in zip(times, *cols)))


def moved_arms(trace: Trace, new_moves: list[Move], arm_id: int,
               by_axis: dict[tuple[int, int], list[Move]] | None = None) -> list[int]:
    """The picking arm first, then every other arm a new move touches (x of an arm, z of its beam)."""
    by = _split(trace, new_moves) if by_axis is None else by_axis
    out = [arm_id]
    for a in range(trace.num_arms):
        if a != arm_id and ((0, a) in by or (1, a) in by or (2, trace.arm_group[a]) in by):
            out.append(a)
    return out


def assignment_targets(trace: Trace, new_moves: list[Move], arm_id: int,
                       rest_m: np.ndarray) -> tuple[ArmTargets, ...]:
    """Timed targets of every arm that ``new_moves`` move, the picking arm ``arm_id`` first.

    Args:
        trace: The session's trace.
        new_moves: Moves appended by the decision, in time order.
        arm_id: The picking arm.
        rest_m: Every arm's resting ``(x, y, z)`` before the decision, shape ``[A, 3]``.
    """
    by = _split(trace, new_moves)
    return tuple(arm_targets(trace, new_moves, a, rest_m[a], by) for a in moved_arms(trace, new_moves, arm_id, by))
