"""The planning service on grpc.aio: every call a coroutine of one event loop, the handlers inline.

gRPC's sync server hands every call from its C core to a thread of a Python thread pool and
the reply back; in a burst of calls (20 robots starting together) the pool's threads take turns
at the interpreter, and each call's request and response wait for those turns. Here a call
never changes threads: grpc.aio delivers it to the event loop, the loop runs the servicer's
handler (:class:`~harvestplan.service.server.PlannerService`, the same code as the sync server:
the session's lock, the limits, the decision, the journal commit before the reply) to its end,
then sends the reply. The handlers are short (a decision is a few ms at most) and never wait
on another call, so running them one at a time in the loop is what the sync server's one event
slot (``Limits.concurrent_events = 1``) did, without the hand-overs between threads. Events
(Detect, Report, Next, Close) take turns in the sync server's order too, earliest deadline first
with the same slack (:class:`~harvestplan.service.scheduling.LoopTurns`): when calls arrive faster
than they are handled (a start burst), a decision that arrived after a queued Detect goes first.
``GetState`` runs at once. ``CreateSession`` alone runs in the loop's executor (a thread): it may
build a planner, load a policy or wait for the warm-up, seconds that must not stop the loop.

A handler refuses a call through its context's ``abort``; here the context the handlers get is
:data:`_RAISE`, whose ``abort`` raises :class:`Refusal`, and the coroutine ends the call with the
real (awaitable) ``abort``: the same statuses and messages as the sync server.

:class:`AioServer` runs the loop in a thread of its own and has the sync server's surface
(``start``, ``stop(grace).wait()``), so ``serve``, the tests and the live view (a thread of its
own, reading the servicer's sessions under their locks) use either server alike.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import AsyncIterator, Callable, Coroutine
from typing import Any, NoReturn, TypeVar

import grpc

from harvestplan.errors import HarvestPlanError
from harvestplan.service.auth import AioTokenInterceptor
from harvestplan.service.proto import harvestplan_pb2 as pb
from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc
from harvestplan.service.scheduling import LoopTurns
from harvestplan.service.server import PlannerService

__all__ = ["AioPlannerServicer", "AioServer", "Refusal"]

T = TypeVar("T")
R = TypeVar("R")


class Refusal(Exception):
    """A handler refused its call: the status and message to end it with."""

    def __init__(self, code: grpc.StatusCode, details: str) -> None:
        super().__init__(details)
        self.code, self.details = code, details


class _Raiser:
    """The context the handlers get: ``abort`` raises :class:`Refusal` (see the module docstring)."""

    def abort(self, code: grpc.StatusCode, details: str) -> NoReturn:
        raise Refusal(code, details)


_RAISE = _Raiser()


async def _refuse(context: grpc.aio.ServicerContext, refusal: Refusal) -> NoReturn:
    """End the call with the refusal's status (grpc.aio's ``abort`` raises)."""
    await context.abort(refusal.code, refusal.details)
    raise AssertionError("grpc.aio's abort returned")  # it never does


def _inline(name: str, kind: str | None) -> Callable[..., Coroutine[Any, Any, Any]]:
    """An async handler that runs ``PlannerService.<name>`` in the event loop (an event of ``kind`` on its turn)."""
    async def handler(self: AioPlannerServicer, request: Any, context: grpc.aio.ServicerContext) -> Any:
        try:
            return await self.run(kind, getattr(self.service, name), request)
        except Refusal as r:
            await _refuse(context, r)
    handler.__name__ = handler.__qualname__ = name
    handler.__doc__ = f"``PlannerService.{name}``, inline in the event loop" + (" on its turn." if kind else ".")
    return handler


class AioPlannerServicer(pb_grpc.PlannerServicer):
    """The grpc.aio servicer of a :class:`~harvestplan.service.server.PlannerService` (see the module docstring)."""

    def __init__(self, service: PlannerService) -> None:
        self.service = service
        self.turns = service.loop_turns = LoopTurns(service.slack_s)

    async def run(self, kind: str | None, handler: Callable[[T, _Raiser], R], request: T) -> R:
        """``handler(request)`` inline; an event (``kind`` given) on its turn (:class:`LoopTurns`), its arrival noted
        for the marks (the wait for the turn is their queue stage, as on the sync server)."""
        if kind is None:
            return handler(request, _RAISE)
        arrived_s = time.perf_counter()
        await self.turns.wait(kind)
        try:
            self.service.arrival_s = arrived_s
            return handler(request, _RAISE)
        finally:
            self.service.arrival_s = None  # read by the handler's event, if it got that far
            self.turns.done()

    Detect = _inline("Detect", "detect")
    Report = _inline("Report", "report")
    Next = _inline("Next", "next")
    CloseSession = _inline("CloseSession", "close")
    GetState = _inline("GetState", None)

    async def CreateSession(self, request: pb.CreateSessionRequest,  # noqa: N802
                            context: grpc.aio.ServicerContext) -> pb.SessionInfo:
        """``PlannerService.CreateSession`` in the loop's executor (it may load a planner: see the module docstring)."""
        try:
            return await asyncio.get_running_loop().run_in_executor(None, self.service.CreateSession, request, _RAISE)
        except Refusal as r:
            await _refuse(context, r)

    async def Play(self, request_iterator: AsyncIterator[pb.Event],  # noqa: N802
                   context: grpc.aio.ServicerContext) -> AsyncIterator[pb.EventReply]:
        """The robot loop on one stream: each event through its handler, inline, its reply sent in order."""
        try:
            with self.service.stream_slot(_RAISE):
                async for event in request_iterator:
                    yield await self.run(event.WhichOneof("event") or "next", self.service.stream_event, event)
        except Refusal as r:
            await _refuse(context, r)


class AioServer:
    """A grpc.aio server of ``service`` on ``address``, its event loop in a thread of its own; bound at once
    (``port``), serving from :meth:`start`.

    Args:
        service: The servicer's sessions and handlers.
        address: ``host:port`` (port 0: a free one).
        token: Required bearer token (None: none).
        credentials: TLS server credentials (None: plain).
        options: gRPC channel options.

    Raises:
        HarvestPlanError: ``address`` cannot be listened on.
    """

    def __init__(self, service: PlannerService, address: str, *, token: str | None = None,
                 credentials: grpc.ServerCredentials | None = None,
                 options: list[tuple[str, Any]] | None = None) -> None:
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="grpc-aio-loop", daemon=True)
        self._thread.start()
        self._stopped = threading.Event()
        try:
            self._server, self.port = self._run(self._make(service, address, token, credentials, options or []))
        except BaseException:
            self._close_loop()
            raise
        if self.port == 0:
            self._close_loop()
            raise HarvestPlanError(f"cannot listen on {address}; is the port free and the host this machine's?")

    def _run(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run ``coro`` in the loop and wait for its result."""
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result()

    @staticmethod
    async def _make(service: PlannerService, address: str, token: str | None,
                    credentials: grpc.ServerCredentials | None, options: list[tuple[str, Any]]) -> tuple[Any, int]:
        server = grpc.aio.server(interceptors=[AioTokenInterceptor(token)] if token else None, options=options)
        pb_grpc.add_PlannerServicer_to_server(AioPlannerServicer(service), server)
        port = server.add_insecure_port(address) if credentials is None else server.add_secure_port(address, credentials)
        return server, int(port)

    def start(self) -> None:
        """Start serving."""
        self._run(self._server.start())

    def stop(self, grace: float | None) -> threading.Event:
        """Stop serving (calls in flight get ``grace`` seconds), then the loop; the event is set once stopped."""
        if not self._stopped.is_set():
            self._run(self._server.stop(grace))
            self._close_loop()
        return self._stopped

    def _close_loop(self) -> None:
        self._run(self._loop.shutdown_default_executor())
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join()
        self._loop.close()
        self._stopped.set()
