"""A robot that plays a scene against a planning session (``harvestplan robot-sim``).

:func:`play` is the robot's side of the loop. A :class:`~harvestplan.sim.simulator.Simulator`
of the **true** scene (true positions, hidden attempt needs and drops) is the robot; the
session only hears what a robot would tell it:

* a detection when a fruit appears (``appear_time_s``), at its observed (noisy) position;
* a report at the end of each grasp: outcome, real start and grasp-end times;
* a request for work whenever a group waits (Algorithm 1: when its beam is free).

The robot executes each assignment in its simulator (a decision the true robot cannot take,
a fruit out of its real reach, say, is reported as ``dropped``); a ``wait`` makes the group
sleep until the next event (:meth:`Simulator.yield_turn`). ``speed`` > 0 paces the loop
against the wall clock (1 = real time, 10 = ten times faster); 0 runs as fast as possible.
The same scene, seed and planner give the same run in process and through the service.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from harvestplan import seeds
from harvestplan.online.targets import Assignment
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.trace import Trace


def robot_scene(scene: Scene, seed: int, late_fraction: float = 0.0, late_horizon_s: float = 100.0,
                noise_m: float = 0.0) -> Scene:
    """A scene with late detections and position noise (each from its own seeded stream)."""
    from harvestplan.scene.generators import with_new_detections, with_position_noise

    if late_fraction > 0:
        scene = with_new_detections(scene, seeds.detections_rng(seed), late_fraction, late_horizon_s)
    if noise_m > 0:
        scene = with_position_noise(scene, seeds.noise_rng(seed), noise_m)
    return scene


class SessionClient(Protocol):
    """What the robot needs from a session (in process: :class:`LocalClient`; remote: the gRPC client)."""

    def detect(self, positions_m: np.ndarray, time_s: float) -> list[int]: ...

    def report(self, fruit_id: int, arm_id: int, outcome: str, start_s: float, end_s: float) -> None: ...

    def next(self, group: int, time_s: float) -> Assignment: ...


class LocalClient:
    """A :class:`~harvestplan.online.session.OnlineSession` called directly (no network)."""

    def __init__(self, session: Any) -> None:
        self.session = session

    def detect(self, positions_m: np.ndarray, time_s: float) -> list[int]:
        return self.session.detect(positions_m, time_s=time_s)

    def report(self, fruit_id: int, arm_id: int, outcome: str, start_s: float, end_s: float) -> None:
        self.session.report(fruit_id, arm_id, outcome, start_s=start_s, end_s=end_s)

    def next(self, group: int, time_s: float) -> Assignment:
        return self.session.next(group, time_s=time_s)


@dataclass
class PlayResult:
    """What the robot saw: its true run and the assignments it got.

    Attributes:
        result: Metrics and trace of the true run (the robot's simulator).
        picks: ``(true fruit id, arm id, attempt no, success)`` of every attempt, in order.
        assignments: Every answer the session gave, in order.
        latencies_s: Wall time of every ``next`` call (as the robot measured it).
    """

    result: SimResult
    picks: list[tuple[int, int, int, bool]]
    assignments: list[Assignment] = field(default_factory=list)
    latencies_s: list[float] = field(default_factory=list)


@dataclass(order=True)
class _Report:
    end_s: float
    seq: int
    fruit_id: int = field(compare=False)
    arm_id: int = field(compare=False)
    outcome: str = field(compare=False)
    start_s: float = field(compare=False)


class _Robot:
    """The robot's state during :func:`play`."""

    def __init__(self, client: SessionClient, robot: Robot, scene: Scene, speed: float) -> None:
        self.client, self.robot, self.scene, self.speed = client, robot, scene, float(speed)
        self.sim = Simulator(robot, scene)
        appear_s, observed_m = scene.appear_time_s, scene.observed_m
        assert appear_s is not None and observed_m is not None  # Scene fills both on construction
        self.appear_s, self.observed_m = appear_s, observed_m
        order = np.lexsort((np.arange(scene.num_fruits), appear_s))
        self.to_detect = [int(i) for i in order if np.isfinite(appear_s[i])]
        self.session_id: dict[int, int] = {}  # true fruit -> session fruit
        self.true_id: dict[int, int] = {}
        self.pending: list[_Report] = []
        self.idle: set[int] = set()  # groups told to wait since the last event, or finished
        self.finished: set[int] = set()
        self.wall0 = time.perf_counter()

    def pace(self, t_s: float) -> None:
        if self.speed > 0:
            wait = self.wall0 + t_s / self.speed - time.perf_counter()
            if wait > 0:
                time.sleep(wait)

    def events_until(self, t_s: float) -> None:
        """Send every detection and report due by ``t_s``, in time order (reports first on a tie)."""
        eps = core.EPS
        while True:
            det_t = self.appear_s[self.to_detect[0]] if self.to_detect else np.inf
            rep_t = self.pending[0].end_s if self.pending else np.inf
            if min(det_t, rep_t) > t_s + eps or (not self.pending and not self.to_detect):
                return
            self.idle = {g for g in self.idle if g in self.finished}
            if rep_t <= det_t:
                r = self.pending.pop(0)
                self.pace(r.end_s)
                self.client.report(r.fruit_id, r.arm_id, r.outcome, r.start_s, r.end_s)
            else:
                batch = [i for i in self.to_detect if self.appear_s[i] <= det_t + eps]
                self.to_detect = self.to_detect[len(batch):]
                self.pace(float(det_t))
                ids = self.client.detect(self.observed_m[batch], float(det_t))
                for i, sid in zip(batch, ids):
                    self.session_id[i], self.true_id[sid] = sid, i

    def wait(self, g: int) -> None:
        """The session has nothing for ``g``: sleep until the next event, or finish when none can come."""
        self.idle.add(g)
        if not self.pending and not self.to_detect and len(self.idle) == self.robot.num_groups:
            self.finished.add(g)  # every group waits and nothing is pending: the session has no more work
            self.sim.finish_group()
        else:
            self.sim.yield_turn()

    def trace(self) -> Trace:
        """The robot's simulator's trace (it records one)."""
        assert self.sim.trace is not None  # Simulator(record_trace=True), the default
        return self.sim.trace

    def execute(self, g: int, a: Assignment) -> None:
        sim = self.sim
        self.idle -= {g}
        f = self.true_id[a.fruit_id]
        arm_local = a.arm_id - int(self.robot.group_arm_offsets[g])
        out = sim.decide(f, arm_local)
        if out.passed:  # the real robot cannot do it (out of its true reach): give the fruit up
            self.client.report(a.fruit_id, a.arm_id, "dropped", sim.now_s, sim.now_s)
            return
        attempts = self.trace().attempts
        at = attempts[-1]
        outcome = "picked" if at.success else ("dropped" if at.dropped else "failed")
        self.pending.append(_Report(out.grasp_end_s, len(attempts), a.fruit_id, a.arm_id, outcome,
                                    out.start_s))
        self.pending.sort()


def play(client: SessionClient, robot: Robot, scene: Scene, *, speed: float = 0.0) -> PlayResult:
    """Play ``scene`` (true) against a session; see the module docstring."""
    rb = _Robot(client, robot, scene, speed)
    sim = rb.sim
    assignments, latencies = [], []
    while not sim.done:
        g, t = sim.deciding_group, sim.now_s
        rb.events_until(t)
        rb.pace(t)
        t0 = time.perf_counter()
        a = client.next(g, t)
        latencies.append(time.perf_counter() - t0)
        assignments.append(a)
        if a.kind == "wait":
            rb.wait(g)
        else:
            rb.execute(g, a)
    rb.to_detect = []  # fruits that appear after the run are never seen
    rb.events_until(np.inf)  # the last outcomes
    res = sim.result()
    picks = [(at.fruit_id, at.arm_id, at.attempt_no, at.success) for at in rb.trace().attempts]
    return PlayResult(res, picks, assignments, latencies)
