"""The robot's side of the service: a gRPC client of one session, with sequence numbers and retries.

:class:`ServiceClient` numbers every event and resends it, with the same number, when the
server is unreachable (restarting after a crash, say) until ``retry_s`` runs out: the server
answers a repeat with the reply it journalled, so nothing is lost or applied twice. It has
the same methods as :class:`harvestplan.online.robot.LocalClient`, so
:func:`harvestplan.online.robot.play` runs the same robot against either. Against a server of
several workers (``serve --workers K``), :meth:`ServiceClient.create` follows the
``SessionInfo.redirect`` to the worker that owns the session and talks to it from then on
(:attr:`ServiceClient.address`). With ``stream=True`` the events (Detect, Report, Next, Close) go
over one ``Play`` stream instead of a call each (less of gRPC's work per event, on both sides);
a broken or refused stream is reopened for the next event, and an event whose reply did not
come is resent on the new stream with its number, as a unary call is.
"""

from __future__ import annotations

import queue
import time
from typing import Any

import grpc
import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.online.targets import Assignment
from harvestplan.service.convert import OUTCOME_CODES, assignment_from_pb
from harvestplan.service.proto import harvestplan_pb2 as pb
from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc

_RETRY = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED)
_EVENTS = {"Detect": "detect", "Report": "report", "Next": "next", "CloseSession": "close"}
"""The unary calls that are events, and their field in a ``Play`` stream's Event."""


class ServiceError(HarvestPlanError):
    """The service refused a call (its status and message), or stayed unreachable."""


class ServiceClient:
    """One session on a planning server.

    Args:
        address: ``host:port`` of ``harvestplan serve``.
        session_id: The session's id (creating an existing one resumes it).
        token: Bearer token the server requires.
        tls_ca: PEM of the certificate authority to trust (TLS); None: plain loopback.
        retry_s: How long to keep resending while the server is unreachable.
        call_timeout_s: Deadline of one call (unary; a stream's events have none: a server that goes away
            ends the stream, and the event is resent on a new one).
        stream: Send the events over one ``Play`` stream (see the module docstring).
        connect_s: How long :meth:`create` waits to reach the server at all before it gives up with a message
            naming the address (a server that was reached once is waited for ``retry_s``).
    """

    def __init__(self, address: str, session_id: str, *, token: str | None = None, tls_ca: bytes | None = None,
                 retry_s: float = 60.0, call_timeout_s: float = 10.0, stream: bool = False,
                 connect_s: float = 10.0) -> None:
        self.session_id, self.tls_ca, self.stream = session_id, tls_ca, bool(stream)
        self._outbox: queue.SimpleQueue | None = None
        self._replies: Any = None
        self._connect(address)
        self.metadata = (("authorization", f"Bearer {token}"),) if token else ()
        self.retry_s, self.call_timeout_s, self.connect_s = float(retry_s), float(call_timeout_s), float(connect_s)
        self.seq = 0
        self.retries = 0

    def _connect(self, address: str) -> None:
        self.address = address
        self.channel = (grpc.insecure_channel(address) if self.tls_ca is None
                        else grpc.secure_channel(address, grpc.ssl_channel_credentials(self.tls_ca)))
        self.stub = pb_grpc.PlannerStub(self.channel)

    def close_channel(self) -> None:
        """Close the connection (the session stays on the server)."""
        self._end_stream()
        self.channel.close()

    def _end_stream(self) -> None:
        if self._outbox is not None:
            self._outbox.put(None)  # the request iterator ends: the stream closes
        self._outbox = self._replies = None

    def _over_stream(self, method: str, request: Any) -> Any:
        """One event on the ``Play`` stream (opened now if none is), and its reply."""
        if self._outbox is None:
            self._outbox = queue.SimpleQueue()
            self._replies = self.stub.Play(iter(self._outbox.get, None), metadata=self.metadata)
        field = _EVENTS[method]
        self._outbox.put(pb.Event(**{field: request}))
        try:
            return getattr(next(self._replies), field)
        except (grpc.RpcError, StopIteration):
            self._end_stream()  # refused or broken: the next event opens a new stream
            raise

    def call(self, method: str, request: Any) -> Any:
        """One call, resent while the server is unreachable or asks to slow down."""
        deadline = time.monotonic() + self.retry_s
        pause = 0.05
        while True:
            try:
                if self.stream and method in _EVENTS:
                    return self._over_stream(method, request)
                return getattr(self.stub, method)(request, timeout=self.call_timeout_s, metadata=self.metadata,
                                                  wait_for_ready=True)
            except StopIteration:
                raise ServiceError(f"{method}: the server ended the stream without a reply") from None
            except grpc.RpcError as exc:
                code = exc.code()
                slow_down = code == grpc.StatusCode.RESOURCE_EXHAUSTED and "events/s" in (exc.details() or "")
                if (code not in _RETRY and not slow_down) or time.monotonic() > deadline:
                    raise ServiceError(f"{method}: {code.name}: {exc.details()}") from None
                self.retries += 1
                time.sleep(pause)
                pause = min(1.0, pause * 2)

    def create(self, *, robot: str = "paper", planner: str = "greedy", seed: int = 0, max_fruits: int = 0,
               planner_options: dict[str, str] | None = None) -> pb.SessionInfo:
        """Create (or resume) the session, on the worker that owns it; later events continue after its ``last_seq``."""
        request = pb.CreateSessionRequest(session_id=self.session_id, robot=robot, planner=planner, seed=seed,
                                          max_fruits=max_fruits, planner_options=planner_options or {})
        self._reach()
        info = self.call("CreateSession", request)
        if info.redirect:  # another worker owns the session: from now on, talk to that one
            self.close_channel()
            self._connect(info.redirect)
            self._reach()
            info = self.call("CreateSession", request)
            if info.redirect:
                raise ServiceError(f"CreateSession: the worker at {self.address} redirects again, to {info.redirect}; "
                                   "its workers disagree (restart the server)")
        self.seq = int(info.last_seq)
        return info

    def _reach(self) -> None:
        """Wait (``connect_s`` at most) until the channel is connected.

        Raises:
            ServiceError: Nothing answered at the address in time.
        """
        try:
            grpc.channel_ready_future(self.channel).result(timeout=self.connect_s)
        except grpc.FutureTimeoutError:
            raise ServiceError(f"cannot reach the planning service at {self.address} within {self.connect_s:g} s; is "
                               "`harvestplan serve` running there (and the port, and with TLS the CA, right)?") from None

    def _next_seq(self) -> int:
        self.seq += 1
        return self.seq

    def detect(self, positions_m: np.ndarray, time_s: float) -> list[int]:
        pts = [pb.Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(positions_m).reshape(-1, 3)]
        rep = self.call("Detect", pb.DetectRequest(session_id=self.session_id, seq=self._next_seq(), time_s=time_s,
                                                   positions=pts))
        return list(rep.fruit_ids)

    def report(self, fruit_id: int, arm_id: int, outcome: str, start_s: float, end_s: float) -> None:
        self.call("Report", pb.ReportRequest(session_id=self.session_id, seq=self._next_seq(), fruit_id=fruit_id,
                                             arm_id=arm_id, outcome=OUTCOME_CODES[outcome], start_s=start_s,
                                             end_s=end_s))

    def next(self, group: int, time_s: float) -> Assignment:
        rep = self.call("Next", pb.NextRequest(session_id=self.session_id, seq=self._next_seq(), group=group,
                                               time_s=time_s))
        return assignment_from_pb(rep)

    def close(self) -> None:
        """End the session on the server."""
        self.call("CloseSession", pb.CloseRequest(session_id=self.session_id, seq=self._next_seq()))

    def state(self) -> pb.SessionState:
        """The session's last seq and counts."""
        return self.call("GetState", pb.StateRequest(session_id=self.session_id))
