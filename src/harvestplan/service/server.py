"""The gRPC servicer: sessions, sequence numbers, limits, the journal, the token.

Every event (Detect, Report, Next, CloseSession) of a session runs under that session's lock:

1. ``seq <= last_seq``: a repeat; the reply journalled the first time is returned.
2. ``seq != last_seq + 1``: refused (FAILED_PRECONDITION, "expected seq N"); nothing changes.
3. limits: events per session, events per second (a token bucket); RESOURCE_EXHAUSTED.
4. applied to the :class:`~harvestplan.online.session.OnlineSession`; a bad event raises
   :class:`~harvestplan.errors.HarvestPlanError` before it changes anything and is answered
   INVALID_ARGUMENT;
5. journalled (committed), then answered.

``Play`` (a bidirectional stream) carries the same events of one robot loop, each through its
unary handler above, so a stream changes the transport and nothing else (see
:meth:`PlannerService.Play`).

On start, :meth:`PlannerService.resume` replays the journal: every open session is back.

Warm-up: a planner's first decision in a process compiles (or loads from numba's cache) its
kernels, and a learned planner also imports PyTorch and loads its policy file: seconds, which
must not land inside a robot's ``Next``. :meth:`PlannerService.warm` plays a tiny scene
through a throwaway session of each planner; :func:`~harvestplan.service.serving.build_server` (``warm=...``) runs it in the
background at start, and ``CreateSession`` of a planner not warmed yet runs it first (or
waits for the background one), so the cost is paid once, before any decision.

Concurrency: with the ``sync`` server (:mod:`harvestplan.service.serving`) gRPC's thread pool runs
calls (one thread per call in flight; the pool has room for one call of every open session, so a
slow ``CreateSession`` never queues a ``Next``); with the ``aio`` server the handlers run one at a
time in its event loop (:mod:`harvestplan.service.aio`), taking their turns in the order below. Events of one session are serialised by its lock, and events of all sessions are applied and
journalled at most ``Limits.concurrent_events`` at a time (default 1): unbounded, 20 threads
each planned a little, released the interpreter in the SQLite commit and waited for all the
others to get it back (docs/benchmarks.md, session 4). Queued events go earliest deadline
first (:mod:`harvestplan.service.scheduling`): decisions and outcomes at once, a Detect after
at most ``Limits.detect_slack_s`` behind them, so a robot's start burst of detections does not
hold up the decisions of robots already at work. ``build_server(settle=True)`` (``serve``)
also shortens the interpreter's switch interval and freezes the garbage collector's view of
the loaded libraries after the warm-up (a full collection was a 213 ms stall of every session).
Durability: an event is committed (in the log) before it is answered, never after (see
:mod:`harvestplan.service.journal`).
"""

from __future__ import annotations

import logging
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, NoReturn, Protocol

import grpc
from google.protobuf.message import Message

from harvestplan.errors import HarvestPlanError
from harvestplan.service.convert import OUTCOME_NAMES, assignment_to_pb, detect_points, session_config
from harvestplan.service.hosting import MARKS, Hosted, Limits, new_session, replay_event, warm_planner
from harvestplan.service.journal import Journal
from harvestplan.service.proto import harvestplan_pb2 as pb
from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc
from harvestplan.service.scheduling import EventSlots, LoopTurns

log = logging.getLogger(__name__)


class Aborter(Protocol):
    """What the handlers need of a call's context: ``abort`` (raises; :class:`grpc.ServicerContext` has it, and the
    grpc.aio server's stand-in, :mod:`harvestplan.service.aio`)."""

    def abort(self, code: grpc.StatusCode, details: str) -> NoReturn:
        """End the call with ``code`` and ``details``."""

_STREAM_HANDLERS = {"detect": "Detect", "report": "Report", "next": "Next", "close": "CloseSession"}
"""The unary handler of each event kind of a Play stream."""

__all__ = ["MARKS", "Aborter", "Hosted", "Limits", "PlannerService"]

SWITCH_INTERVAL_S = 0.0002
"""The server process's thread switch interval (Python's default is 5 ms): a thread that wants the interpreter
(gRPC's poll thread with a new call, a handler back from its SQLite commit) waits at most this long for the
thread that holds it. A unary call passes the interpreter between gRPC's threads and a handler several times,
so in a burst of calls each hand-over's wait adds up: 0.2 ms instead of 1 ms took the start burst's p99 from
13 to 9-10 ms (docs/benchmarks.md, session 6)."""


class PlannerService(pb_grpc.PlannerServicer):
    """Sessions behind gRPC (see the module docstring).

    Args:
        journal: Where sessions are journalled.
        limits: Bounds on sessions, fruits, events and rate.
        shard: ``(this worker's index, every worker's host:port)`` when the server runs several workers
            (:mod:`harvestplan.service.workers`): sessions another worker owns are redirected there.
    """

    def __init__(self, journal: Journal, limits: Limits | None = None,
                 shard: tuple[int, tuple[str, ...]] | None = None) -> None:
        from harvestplan.planners.registry import available_planners

        self.journal = journal
        self.limits = limits or Limits()
        self.hosted: dict[str, Hosted] = {}
        self.shard = shard if shard is not None and len(shard[1]) > 1 else None
        self._lock = threading.Lock()
        self._streams = 0  # Play streams open now
        self._warm_lock = threading.Lock()
        slack_s = {"detect": self.limits.detect_slack_s, "close": self.limits.detect_slack_s}
        self._slots = EventSlots(self.limits.concurrent_events, slack_s)
        self.slack_s = slack_s
        self.arrival_s: float | None = None  # set by the aio servicer: when the next event handled arrived
        self.loop_turns: LoopTurns | None = None  # the aio servicer's turns (for queued_events)
        self.warmed: dict[str, float] = {}  # planner -> seconds its warm-up took
        self.warm_done = threading.Event()  # set once the start's warm-up (and the settling) is over
        available_planners()  # load the registry once here: it is not safe to load from many threads at once

    @property
    def queued_events(self) -> int:
        """Events waiting for a slot (or, on the aio server, for their turn in its loop) now."""
        return self._slots.waiting + (0 if self.loop_turns is None else self.loop_turns.waiting)

    # ----- warm-up ---------------------------------------------------------------------------
    def warm(self, planners: tuple[str, ...] | list[str]) -> None:
        """Compile and load what each planner's decisions need, before any session asks (see the module docstring)."""
        for name in planners:
            self._warm_one(name)

    def _warm_one(self, name: str) -> None:
        if name in self.warmed:
            return
        with self._warm_lock:
            if name in self.warmed:
                return
            t0 = time.perf_counter()
            try:
                warm_planner(name)
            except (HarvestPlanError, ImportError) as exc:  # the session's own creation reports it
                log.warning("warm-up of planner %s failed: %s", name, exc)
            self.warmed[name] = time.perf_counter() - t0
            log.info("planner %s warmed up in %.2f s", name, self.warmed[name])

    # ----- workers ---------------------------------------------------------------------------
    def elsewhere(self, session_id: str) -> str | None:
        """host:port of the worker that owns ``session_id`` when that is not this one, else None."""
        if self.shard is None:
            return None
        from harvestplan.service.workers import owner

        k = owner(session_id, len(self.shard[1]))
        return None if k == self.shard[0] else self.shard[1][k]

    # ----- restart ---------------------------------------------------------------------------
    def resume(self) -> int:
        """Rebuild every open session from the journal; returns how many.

        Raises:
            HarvestPlanError: The journal holds an open session another worker owns (restarted with another
                ``--workers``).
        """
        opened = self.journal.sessions(open_only=True)
        for sid, _, _ in opened:
            if self.elsewhere(sid) is not None:
                raise HarvestPlanError(f"journal {self.journal.path} holds open session {sid!r} of another worker: "
                                       "restart with the --workers it was served with")
        for sid, config, _ in opened:
            h = Hosted(sid, config, new_session(config), tokens=float(self.limits.burst))
            for seq, kind, req, rep, extra in self.journal.events(sid):
                replay_event(h, kind, req, rep, extra)
                h.last_seq = seq
            h.rng_journalled = h.session.rng.bit_generator.state
            self.hosted[sid] = h
            log.info("resumed session %s at seq %d", sid, h.last_seq)
        return len(self.hosted)

    # ----- RPCs ------------------------------------------------------------------------------
    def CreateSession(self, request: pb.CreateSessionRequest, context: Aborter) -> pb.SessionInfo:  # noqa: N802
        """Create a session, or resume one with the same id and parameters."""
        try:
            config = session_config(request, self.limits.default_max_fruits, self.limits.max_fruits)
        except HarvestPlanError as exc:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, str(exc))
        other = self.elsewhere(request.session_id)
        if other is not None:  # another worker owns it: create nothing, send the client there
            return pb.SessionInfo(session_id=request.session_id, planner=config["planner"], redirect=other)
        h = self.hosted.get(request.session_id)
        resumed = h is not None
        if h is None:  # built outside the lock: loading a policy must not hold up other sessions
            self._warm_one(config["planner"])
            try:
                fresh = Hosted(request.session_id, config, new_session(config), tokens=float(self.limits.burst))
            except (HarvestPlanError, TypeError) as exc:
                context.abort(grpc.StatusCode.INVALID_ARGUMENT, f"cannot create the session: {exc}")
            with self._lock:
                h = self.hosted.get(request.session_id)
                resumed = h is not None
                if h is None:
                    if sum(not x.closed for x in self.hosted.values()) >= self.limits.max_sessions:
                        context.abort(grpc.StatusCode.RESOURCE_EXHAUSTED,
                                      f"this server holds at most {self.limits.max_sessions} open sessions")
                    try:
                        self.journal.create(request.session_id, config)
                    except sqlite3.IntegrityError:
                        context.abort(grpc.StatusCode.ALREADY_EXISTS,
                                      f"session id {request.session_id} was used before; choose another id")
                    self.hosted[request.session_id] = h = fresh
        if h.config != config:
            context.abort(grpc.StatusCode.ALREADY_EXISTS,
                          f"session {request.session_id} exists with other parameters; choose another id")
        rb = h.session.robot
        return pb.SessionInfo(session_id=h.session_id, planner=config["planner"], last_seq=h.last_seq, resumed=resumed,
                              arms_per_group=[len(g.arms) for g in rb.groups])

    def Detect(self, request: pb.DetectRequest, context: Aborter) -> pb.DetectReply:  # noqa: N802
        """Add detected fruits."""
        def apply(h: Hosted) -> tuple[pb.DetectReply, None]:
            pts = detect_points(request)
            frame = "camera" if request.frame == pb.CAMERA else "base"
            ids = h.session.detect(pts, time_s=request.time_s, frame=frame)
            return pb.DetectReply(fruit_ids=ids), None
        return self._event(request, context, "detect", apply, pb.DetectReply)

    def Report(self, request: pb.ReportRequest, context: Aborter) -> pb.ReportReply:  # noqa: N802
        """An attempt's outcome and real times."""
        def apply(h: Hosted) -> tuple[pb.ReportReply, None]:
            outcome = OUTCOME_NAMES.get(request.outcome)
            if outcome is None:
                raise HarvestPlanError("outcome must be PICKED, FAILED or DROPPED")
            shift = h.session.report(request.fruit_id, request.arm_id, outcome, start_s=request.start_s,
                                     end_s=request.end_s)
            return pb.ReportReply(shift_s=shift), None
        return self._event(request, context, "report", apply, pb.ReportReply)

    def Next(self, request: pb.NextRequest, context: Aborter) -> pb.Assignment:  # noqa: N802
        """The next assignment of a waiting group."""
        def apply(h: Hosted) -> tuple[pb.Assignment, dict[str, Any] | None]:
            t0 = time.perf_counter()
            a = h.session.next(request.group, time_s=request.time_s)
            h.latencies_s.append(time.perf_counter() - t0)
            del h.latencies_s[:-10000]
            rng = h.session.rng.bit_generator.state
            if rng == h.rng_journalled:  # unchanged (greedy never draws): replay keeps the state it has
                return assignment_to_pb(a), None
            h.rng_journalled = rng
            return assignment_to_pb(a), {"rng": rng}
        return self._event(request, context, "next", apply, pb.Assignment)

    def CloseSession(self, request: pb.CloseRequest, context: Aborter) -> pb.CloseReply:  # noqa: N802
        """End a session (it is kept in the journal, not resumed)."""
        def apply(h: Hosted) -> tuple[pb.CloseReply, None]:
            h.closed = True
            return pb.CloseReply(), None
        reply = self._event(request, context, "close", apply, pb.CloseReply)
        self.journal.mark_closed(request.session_id)
        with self._lock:  # closed sessions stay viewable, the oldest beyond max_sessions are let go
            closed = [sid for sid, h in self.hosted.items() if h.closed]
            for sid in closed[: max(0, len(closed) - self.limits.max_sessions)]:
                del self.hosted[sid]
        return reply

    @contextmanager
    def stream_slot(self, context: Aborter) -> Iterator[None]:
        """Hold one of the ``Limits.max_sessions`` stream places while a ``Play`` stream is open (refused when none
        is free: each holds a thread of the sync server's pool while it is open; the pool keeps room for the unary
        calls)."""
        with self._lock:
            if self._streams >= self.limits.max_sessions:
                context.abort(grpc.StatusCode.RESOURCE_EXHAUSTED,
                              f"this server holds at most {self.limits.max_sessions} open streams; close one")
            self._streams += 1
        try:
            yield
        finally:
            with self._lock:
                self._streams -= 1

    def stream_event(self, event: pb.Event, context: Aborter) -> pb.EventReply:
        """One event of a ``Play`` stream through its unary handler, and its reply."""
        which = event.WhichOneof("event")
        if which is None:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "an Event needs one of detect, report, next, close")
        reply = getattr(self, _STREAM_HANDLERS[which])(getattr(event, which), context)
        return pb.EventReply(**{which: reply})

    def Play(self, request_iterator: Iterator[pb.Event], context: Aborter) -> Iterator[pb.EventReply]:  # noqa: N802
        """The robot loop on one stream: each event through its unary handler, its reply sent in order.

        A refused event ends the stream with its unary status. At most ``Limits.max_sessions`` streams are open
        at once (:meth:`stream_slot`)."""
        with self.stream_slot(context):
            for event in request_iterator:
                yield self.stream_event(event, context)

    def GetState(self, request: pb.StateRequest, context: Aborter) -> pb.SessionState:  # noqa: N802
        """Where a session stands (its last seq, counts)."""
        h = self._get(request.session_id, context)
        with h.lock:
            c = h.session.counts()
            return pb.SessionState(session_id=h.session_id, last_seq=h.last_seq, fruits=c["fruits"],
                                   picked=c["picked"], remaining=c["remaining"], closed=h.closed)

    # ----- the event pipeline ------------------------------------------------------------
    def _get(self, session_id: str, context: Aborter) -> Hosted:
        h = self.hosted.get(session_id)
        if h is None:
            other = self.elsewhere(session_id)
            context.abort(grpc.StatusCode.NOT_FOUND, f"no session {session_id!r}; create it first" if other is None
                          else f"session {session_id!r} lives on the worker at {other}; send its calls there")
        return h

    def _event(self, request: Any, context: Aborter, kind: str,
               apply: Callable[[Hosted], tuple[Any, dict[str, Any] | None]], reply_type: type[Message]) -> Any:
        t0, c0 = time.perf_counter() if self.arrival_s is None else self.arrival_s, time.thread_time()
        self.arrival_s = None
        h = self._get(request.session_id, context)
        with h.lock:
            seq = int(request.seq)
            if 1 <= seq <= h.last_seq:
                stored = self.journal.reply(h.session_id, seq)
                if stored is None or stored[0] != kind:
                    context.abort(grpc.StatusCode.INVALID_ARGUMENT, f"seq {seq} was a {stored and stored[0]} event, not {kind}")
                return reply_type.FromString(stored[1])
            if seq != h.last_seq + 1:
                context.abort(grpc.StatusCode.FAILED_PRECONDITION, f"expected seq {h.last_seq + 1}, got {seq}")
            if h.closed:
                context.abort(grpc.StatusCode.FAILED_PRECONDITION, f"session {h.session_id} is closed")
            self._check_limits(h, context)
            with self._slots.turn(kind):
                t_locked = time.perf_counter()
                try:
                    reply, extra = apply(h)
                except HarvestPlanError as exc:
                    context.abort(grpc.StatusCode.INVALID_ARGUMENT, str(exc))
                reply.seq = seq
                t_planned = time.perf_counter()
                self.journal.append(h.session_id, seq, kind, request.SerializeToString(), reply.SerializeToString(),
                                    extra)
                h.last_seq = seq
            if kind == "next":
                t1, cpu_s = time.perf_counter(), time.thread_time() - c0
                h.handler_s.append((t1 - t0, cpu_s))
                h.next_marks.append((seq, t0, t_locked, t_planned, t1, cpu_s))
                del h.handler_s[:-10000], h.next_marks[:-10000]
            return reply

    def _check_limits(self, h: Hosted, context: Aborter) -> None:
        lim = self.limits
        if h.last_seq >= lim.max_events:
            context.abort(grpc.StatusCode.RESOURCE_EXHAUSTED, f"session {h.session_id} reached {lim.max_events} events")
        now = time.monotonic()
        h.tokens = min(float(lim.burst), h.tokens + (now - h.refill_t) * lim.rate_per_s)
        h.refill_t = now
        if h.tokens < 1.0:
            context.abort(grpc.StatusCode.RESOURCE_EXHAUSTED,
                          f"more than {lim.rate_per_s:g} events/s on session {h.session_id}; slow down and resend")
        h.tokens -= 1.0
