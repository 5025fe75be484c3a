"""What the server holds per session, its limits, and how a session is rebuilt (journal replay, warm-up).

Kept apart from :mod:`harvestplan.service.server` (the gRPC servicer and its event pipeline): the
data a hosted session carries, the bounds every session runs under, and the two ways a session is
built outside a client's call: replayed from the journal on restart (:func:`replay_event`), and the
throwaway session that warms a planner up (:func:`warm_planner`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harvestplan.online.session import OnlineSession
from harvestplan.robot.io import load_robot
from harvestplan.service.convert import OUTCOME_NAMES, assignment_from_pb, camera_of, detect_points
from harvestplan.service.proto import harvestplan_pb2 as pb


@dataclass(frozen=True)
class Limits:
    """What one server and each of its sessions may hold and do.

    Attributes:
        max_sessions: Open sessions per server, and closed ones it keeps for the live view (the oldest beyond
            this are let go when another closes; :mod:`harvestplan.service.web`).
        default_max_fruits: Fruits per session when the client asks for none.
        max_fruits: The most fruits a client may ask for.
        max_events: Events per session.
        rate_per_s: Sustained events per second per session.
        burst: Events a session may send at once above the rate.
        concurrent_events: Events (of all sessions) applied and journalled at once; the others wait
            their turn (0: no bound). See :mod:`harvestplan.service.server`.
        detect_slack_s: How long a queued Detect or Close may wait behind decisions (Next, Report) that
            arrived after it (:class:`~harvestplan.service.scheduling.EventSlots`).
    """

    max_sessions: int = 64
    default_max_fruits: int = 256
    max_fruits: int = 1000
    max_events: int = 200_000
    rate_per_s: float = 2000.0
    burst: int = 4000
    concurrent_events: int = 1
    detect_slack_s: float = 0.2


@dataclass
class Hosted:
    """One session on the server."""

    session_id: str
    config: dict[str, Any]
    session: OnlineSession
    lock: threading.Lock = field(default_factory=threading.Lock)
    last_seq: int = 0
    closed: bool = False
    tokens: float = 0.0
    refill_t: float = field(default_factory=time.monotonic)
    latencies_s: list[float] = field(default_factory=list)
    handler_s: list[tuple[float, float]] = field(default_factory=list)  # Next: (wall, CPU) from arrival to commit
    next_marks: list[tuple[float, ...]] = field(default_factory=list)  # Next: see :data:`MARKS`
    rng_journalled: Mapping[str, Any] | None = None  # the planner's random state as last journalled


MARKS = ("seq", "enter_s", "locked_s", "planned_s", "journalled_s", "cpu_s")
"""What :attr:`Hosted.next_marks` holds per Next: its seq, then ``time.perf_counter()`` (the system-wide
monotonic clock on Linux, comparable across processes) when the handler was entered, had the session's
lock and an event slot (``Limits.concurrent_events``), had the decision, had the journal commit; then the handler's CPU time. The live view's
``/api/timings`` serves them, for a per-stage split of a Next's time (benchmarks/profile_service.py)."""


def new_session(config: dict[str, Any]) -> OnlineSession:
    robot = load_robot(config["robot"])
    return OnlineSession(robot, config["planner"], seed=config["seed"], max_fruits=config["max_fruits"],
                         camera=camera_of(config), planner_options=config["planner_options"])


def replay_event(h: Hosted, kind: str, req: bytes, rep: bytes, extra: dict[str, Any] | None) -> None:
    """Apply one journalled event to a session being rebuilt (decisions as journalled, with the random state)."""
    s = h.session
    if kind == "detect":
        r = pb.DetectRequest.FromString(req)
        s.detect(detect_points(r), time_s=r.time_s,
                 frame="camera" if r.frame == pb.CAMERA else "base")
    elif kind == "report":
        r = pb.ReportRequest.FromString(req)
        s.report(r.fruit_id, r.arm_id, OUTCOME_NAMES[r.outcome], start_s=r.start_s, end_s=r.end_s)
    elif kind == "next":
        r, a = pb.NextRequest.FromString(req), assignment_from_pb(pb.Assignment.FromString(rep))
        s.replay_next(r.group, r.time_s, a.fruit_id, a.arm_id, (extra or {}).get("rng"))
    elif kind == "close":
        h.closed = True




def warm_planner(name: str) -> None:
    """Play a three-fruit scene (one retry, one late detection) through a throwaway session of ``name``."""
    from harvestplan.online.robot import LocalClient, play
    from harvestplan.robot.io import paper_robot
    from harvestplan.scene.scene import Scene

    robot = paper_robot()
    pos = np.array([(0.3, 0.1, 0.4), (0.8, 0.15, 1.0), (0.5, 0.2, 1.6)])
    scene = Scene(pos, attempts_needed=np.array([1, 2, 1]), appear_time_s=np.array([0.0, 0.0, 5.0]), name="warm-up")
    play(LocalClient(OnlineSession(robot, name, seed=0, max_fruits=3)), robot, scene)


