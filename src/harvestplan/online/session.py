"""An online planning session: detections and pick reports in, timed assignments out.

The session holds a :class:`~harvestplan.sim.clocked.ClockedSimulator` of what the robot
knows (observed positions of the fruits detected so far, every next attempt assumed to
succeed) and a planner from the registry. Events come from the robot:

* :meth:`OnlineSession.detect` adds fruits (base frame, or camera frame through the camera's
  extrinsics given once);
* :meth:`OnlineSession.next` answers a waiting group with an :class:`Assignment`: the pick,
  its predicted stage times and the timed targets of every arm that moves (the plan file's
  waypoint form), or ``wait`` when the group has nothing to do until the next event;
* :meth:`OnlineSession.report` takes an attempt's outcome and its real start and grasp-end
  times; the prediction is re-anchored there, so a robot slower or faster than the model
  still gets assignments computed from where it really is.

All times are seconds on the robot's clock (0 at the session start). Bad events raise
:class:`~harvestplan.errors.SessionError` and leave the session as it was.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.errors import HarvestPlanError, SessionError
from harvestplan.online.stepper import Stepper
from harvestplan.online.targets import Assignment, assignment_targets
from harvestplan.planners.base import Planner
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.clocked import OUTCOMES, ClockedSimulator
from harvestplan.sim.state import invalid_status, is_picked

__all__ = ["Assignment", "CameraExtrinsics", "OnlineSession", "PickReport"]


@dataclass(frozen=True)
class CameraExtrinsics:
    """Pose of the camera in the base frame: ``p_base = R @ p_camera + t``.

    Attributes:
        rotation: Rotation matrix ``[3, 3]`` (camera axes in base coordinates).
        translation_m: Camera origin in the base frame ``[3]``.
    """

    rotation: np.ndarray
    translation_m: np.ndarray

    @classmethod
    def from_quaternion(cls, xyzw: tuple[float, float, float, float], translation_m: tuple[float, float, float]
                        ) -> CameraExtrinsics:
        """From a unit quaternion ``(x, y, z, w)`` (ROS order) and a translation."""
        q = np.asarray(xyzw, dtype=np.float64)
        norm = float(np.linalg.norm(q))
        if not np.isfinite(norm) or norm < 1e-9:
            raise SessionError("camera orientation must be a non-zero quaternion (x, y, z, w)")
        x, y, z, w = q / norm
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        t = np.asarray(translation_m, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(t)):
            raise SessionError("camera translation must be three finite numbers (metres)")
        return cls(rot, t)

    def to_base(self, points_m: np.ndarray) -> np.ndarray:
        """Camera-frame points ``[k, 3]`` in the base frame ``[k, 3]``."""
        return points_m @ self.rotation.T + self.translation_m


@dataclass(frozen=True)
class PickReport:
    """One reported attempt (what the live view's Gantt chart shows)."""

    fruit_id: int
    arm_id: int
    outcome: str
    start_s: float
    end_s: float


class OnlineSession:
    """The planner in the robot's loop (see the module docstring).

    Args:
        robot: Robot description.
        planner: A registry name or an online/replanning planner instance.
        seed: Seed of the planner's random generator.
        max_fruits: Fruit capacity (detections beyond it are refused).
        camera: Camera extrinsics for detections given in the camera frame.
        planner_options: Keyword options of the registry factory.
    """

    def __init__(self, robot: Robot, planner: str | Planner = "greedy", *, seed: int = 0, max_fruits: int = 256,
                 camera: CameraExtrinsics | None = None, planner_options: dict[str, Any] | None = None) -> None:
        from harvestplan.planners.registry import get_planner

        if int(max_fruits) < 1:
            raise SessionError(f"max_fruits must be >= 1, got {max_fruits}")
        self.robot = robot
        self.planner = get_planner(planner, **(planner_options or {})) if isinstance(planner, str) else planner
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.camera = camera
        self.max_fruits = int(max_fruits)
        self.sim = ClockedSimulator(robot, Scene(np.zeros((0, 3)), name="online"), k_max=2**62)
        self.stepper = Stepper(self.planner, robot, self.rng)
        self.reports: list[PickReport] = []
        self.assignments: list[Assignment] = []
        self.clock_s = 0.0  # latest time the robot has told us
        self._public: Scene | None = None
        self.decision_times_s: list[float] = []

    # ----- views ---------------------------------------------------------------------------
    @property
    def num_fruits(self) -> int:
        """Fruits detected so far."""
        return self.sim.num_fruits

    def public_scene(self) -> Scene:
        """What the planner plans on: the detected fruits at their observed positions."""
        if self._public is None:
            self._public = Scene(self.sim.pos, None, None, self.sim.appear, None, name="online")
        return self._public

    def counts(self) -> dict[str, int]:
        """``fruits``, ``picked``, ``failed_attempts``, ``invalid`` and ``remaining`` so far."""
        st = self.sim.status[: self.num_fruits]
        A = self.robot.num_arms
        picked = int(np.sum(is_picked(st, A)))
        invalid = int(np.sum(st == invalid_status(self.robot.num_arms)))
        failed = sum(1 for r in self.reports if r.outcome == "failed")
        return {"fruits": self.num_fruits, "picked": picked, "failed_attempts": failed, "invalid": invalid,
                "remaining": self.num_fruits - picked - invalid}

    # ----- events --------------------------------------------------------------------------
    def detect(self, positions_m: np.ndarray | list, *, time_s: float, frame: str = "base") -> list[int]:
        """Add detected fruits; returns their session fruit ids (in the given order).

        Args:
            positions_m: Positions ``[k, 3]``.
            time_s: Detection time (the fruits can be assigned from then on).
            frame: ``"base"`` or ``"camera"`` (needs the session's camera extrinsics).
        """
        p = np.asarray(positions_m, dtype=np.float64)
        p = p.reshape(1, -1) if p.ndim == 1 else p
        if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
            raise SessionError("detections must be finite (x, y, z) triples in metres")
        self._check_time(time_s)
        if frame == "camera":
            if self.camera is None:
                raise SessionError("detections in the camera frame need the camera extrinsics, given when the "
                                   "session is created")
            p = self.camera.to_base(p)
        elif frame != "base":
            raise SessionError(f"frame must be 'base' or 'camera', got {frame!r}")
        if self.num_fruits + len(p) > self.max_fruits:
            raise SessionError(f"the session holds at most {self.max_fruits} fruits (max_fruits); "
                               f"{self.num_fruits} are known and {len(p)} more were sent")
        ids = [int(i) for i in self.sim.add_fruits(p, appear_s=float(time_s))] if len(p) else []  # all checked first
        self._public = None
        self.clock_s = max(self.clock_s, float(time_s))
        return ids

    def report(self, fruit_id: int, arm_id: int, outcome: str, *, start_s: float, end_s: float) -> float:
        """The outcome of an attempt with its real start and grasp end; returns the re-anchoring shift (s)."""
        if outcome not in OUTCOMES:
            raise SessionError(f"outcome must be one of {OUTCOMES}, got {outcome!r}")
        self._check_time(start_s)
        self._check_time(end_s)
        if end_s < start_s:
            raise SessionError(f"an attempt cannot end ({end_s} s) before it starts ({start_s} s)")
        try:
            delta = self.sim.report_attempt(int(fruit_id), int(arm_id), outcome, float(end_s))
        except HarvestPlanError as exc:
            raise SessionError(str(exc)) from None
        self.reports.append(PickReport(int(fruit_id), int(arm_id), outcome, float(start_s), float(end_s)))
        self.clock_s = max(self.clock_s, float(end_s))
        return delta

    def next(self, group: int, *, time_s: float) -> Assignment:
        """The next assignment of ``group``, which waits at ``time_s``."""
        self._turn(group, time_s)
        t0 = time.perf_counter()
        choice = self.stepper.decide(self.sim, self.public_scene(), self.num_fruits)
        a = self._commit(group, time_s, choice)
        self.decision_times_s.append(time.perf_counter() - t0)
        return a

    def replay_next(self, group: int, time_s: float, fruit_id: int, arm_id: int, rng_state: dict | None) -> Assignment:
        """Apply a journalled decision without asking the planner (a restarted server resuming)."""
        self._turn(group, time_s)
        choice = None
        if fruit_id >= 0:
            choice = (int(fruit_id), int(arm_id) - int(self.robot.group_arm_offsets[group]))
            if not self.sim.available_mask()[choice]:
                raise SessionError(f"journalled decision fruit {fruit_id}, arm {arm_id} is not available on replay")
        if rng_state is not None:
            self.rng.bit_generator.state = rng_state
        self.stepper.invalidate()
        return self._commit(group, time_s, choice)

    # ----- internals -----------------------------------------------------------------------
    def _check_time(self, t: float) -> None:
        if not isinstance(t, (int, float)) or not np.isfinite(t) or t < 0:
            raise SessionError(f"times are seconds >= 0 on the robot's clock, got {t!r}")

    def _turn(self, group: int, time_s: float) -> None:
        self._check_time(time_s)
        try:
            self.sim.set_turn(int(group), float(time_s))
        except HarvestPlanError as exc:
            raise SessionError(str(exc)) from None
        self.clock_s = max(self.clock_s, float(time_s))

    def _commit(self, group: int, time_s: float, choice: tuple[int, int] | None) -> Assignment:
        sim = self.sim
        if choice is None:
            sim.end_turn()
            a = Assignment("wait", int(group), decided_s=float(time_s))
            self.assignments.append(a)
            return a
        tr = sim.trace
        assert tr is not None
        k0 = len(tr.moves)
        rest = sim.arm_positions()
        out = sim.decide(*choice)
        new = sorted(tr.moves[k0:], key=lambda m: m.start_s)
        targets = assignment_targets(tr, new, out.arm_id, rest)
        a = Assignment("pick", int(group), out.fruit_id, out.arm_id, float(time_s), out.start_s, out.grasp_end_s,
                       out.place_end_s, targets)
        self.assignments.append(a)
        return a
