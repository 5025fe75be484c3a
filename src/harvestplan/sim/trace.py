"""The trace of a run: every arm's timed stages, every axis motion, every attempt.

Stages (:class:`Segment`) are what a Gantt chart shows: approach, extend, grasp, retract,
place, wait (with its cause) and avoid (pushed aside by another arm or beam). Motions
(:class:`Move`) are the exact trapezoidal moves of each arm's x and y axes and of each
beam's z axis; :meth:`Trace.ee_position` evaluates the end effectors' paths from them
(Fig. 6, animations, the safety checks of the tests). Attempts (:class:`Attempt`) are the
per-pick records of Table 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_progress

STAGES = ("approach", "extend", "grasp", "retract", "place")
WAIT_CAUSES = (
    "",  # no wait
    "arm_busy",  # the chosen arm was still moving (pushed) when its approach could start
    "beam_held",  # the group's own beam was being moved by another group's avoidance push
    "sibling_extended",  # a sibling in the way was still extended (retracting) or moving
    "other_group_aeg",  # a neighbouring beam in the way was held by one of its arms' AEG
    "other_group_moving",  # a neighbouring beam's committed motion could come too close
)


@dataclass(frozen=True)
class Segment:
    """One interval of one arm's timeline (a Gantt bar)."""

    arm_id: int
    kind: str
    start_s: float
    end_s: float
    fruit_id: int = -1
    cause: str = ""

    @property
    def duration_s(self) -> float:
        """Length of the interval."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Move:
    """A rest-to-rest move of one axis: ``entity`` is an arm id (axes x, y) or a group id (z).

    ``linear`` marks the constant-speed x move of an arm tracking a moving fruit (continuous
    platform motion, docs/model.md sec. 9); every other move is trapezoidal (eq. 3).
    """

    axis: str
    entity: int
    start_s: float
    duration_s: float
    from_m: float
    to_m: float
    linear: bool = False

    @property
    def end_s(self) -> float:
        """End of the move."""
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class Attempt:
    """One pick attempt (Table 4): who, what, when, and how it ended."""

    fruit_id: int
    arm_id: int
    attempt_no: int
    decided_s: float
    start_s: float
    grasp_end_s: float
    place_end_s: float
    success: bool
    dropped: bool
    wait_s: float
    wait_cause: str

    @property
    def pick_time_s(self) -> float:
        """Time from when the arm was ready for this pick to the end of its placement (waits included)."""
        return self.place_end_s - (self.start_s - self.wait_s)


@dataclass
class Trace:
    """Everything that happened in a run, in the order it was scheduled."""

    num_arms: int
    num_groups: int
    arm_group: tuple[int, ...]
    home_x_m: tuple[float, ...]
    home_z_m: tuple[float, ...]
    axis_limits: tuple[tuple[float, float], ...]  # (v, a) for x, y, z
    segments: list[Segment] = field(default_factory=list)
    moves: list[Move] = field(default_factory=list)
    attempts: list[Attempt] = field(default_factory=list)

    @classmethod
    def for_robot(cls, robot: Robot) -> Trace:
        """An empty trace for ``robot``."""
        return cls(
            robot.num_arms,
            robot.num_groups,
            tuple(int(g) for g in robot.arm_group),
            tuple(a.home_x for a in robot.arms),
            tuple(g.home_z for g in robot.groups),
            tuple((ax.v_max_mps, ax.a_max_mps2) for ax in (robot.axis_x, robot.axis_y, robot.axis_z)),
        )

    def copy(self) -> Trace:
        """A copy whose lists can grow independently (their items are immutable)."""
        return Trace(self.num_arms, self.num_groups, self.arm_group, self.home_x_m, self.home_z_m,
                     self.axis_limits, list(self.segments), list(self.moves), list(self.attempts))

    # ----- trajectories ---------------------------------------------------------------
    def _axis_moves(self, axis: str, entity: int) -> list[Move]:
        return sorted((m for m in self.moves if m.axis == axis and m.entity == entity), key=lambda m: m.start_s)

    def axis_position(self, axis: str, entity: int, times_s: np.ndarray) -> np.ndarray:
        """Position of one axis at the given times, shape ``[len(times_s)]``."""
        times = np.asarray(times_s, dtype=float)
        if axis == "x":
            p = np.full(times.shape, self.home_x_m[entity])
        elif axis == "y":
            p = np.zeros(times.shape)
        else:
            p = np.full(times.shape, self.home_z_m[entity])
        v, a = self.axis_limits["xyz".index(axis)]
        for m in self._axis_moves(axis, entity):
            after = times >= m.start_s
            sign = 1.0 if m.to_m >= m.from_m else -1.0
            dist = abs(m.to_m - m.from_m)
            if m.linear:
                prog = dist * np.clip((times[after] - m.start_s) / max(m.duration_s, 1e-12), 0.0, 1.0)
            else:
                prog = np.array([axis_progress(dist, v, a, t - m.start_s) for t in times[after]])
            p[after] = m.from_m + sign * prog
        return p

    def ee_position(self, arm_id: int, times_s: np.ndarray) -> np.ndarray:
        """End-effector positions of one arm at the given times, shape ``[len(times_s), 3]``."""
        g = self.arm_group[arm_id]
        return np.stack(
            [self.axis_position("x", arm_id, times_s), self.axis_position("y", arm_id, times_s),
             self.axis_position("z", g, times_s)],
            axis=1,
        )

    def event_times(self) -> np.ndarray:
        """Every instant at which a segment or move starts or ends, sorted, shape ``[k]``."""
        ts = [s.start_s for s in self.segments] + [s.end_s for s in self.segments]
        ts += [m.start_s for m in self.moves] + [m.end_s for m in self.moves]
        return np.unique(np.array(ts, dtype=float)) if ts else np.zeros(0)

    def arm_segments(self, arm_id: int) -> list[Segment]:
        """One arm's segments in time order."""
        return sorted((s for s in self.segments if s.arm_id == arm_id), key=lambda s: (s.start_s, s.end_s))
