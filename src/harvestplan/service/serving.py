"""How a :class:`~harvestplan.service.server.PlannerService` is served: the start-up, and the two gRPC servers.

:func:`build_server` resumes the journal's open sessions, starts the warm-up (and, for ``serve``, the
settling: :func:`_warm_then_freeze`), and puts the servicer behind one of :data:`SERVERS`:

* ``sync``: gRPC's thread-pool server. gRPC's C core hands every call to a Python thread of a
  ``ThreadPoolExecutor`` and takes the reply back from it; in a burst of calls the pool's threads take
  turns at the interpreter (the switch interval, :data:`~harvestplan.service.server.SWITCH_INTERVAL_S`).
* ``aio``: grpc.aio's server (:mod:`harvestplan.service.aio`): every call is a coroutine of one event
  loop and the handlers run inline in it (CreateSession, which may load a policy, in the loop's
  executor), so no call changes threads between its arrival and its reply.

Both run the same handlers, with the same journal semantics (an event is committed before it is
answered), limits, token and TLS, and the same ``Play`` stream.
"""

from __future__ import annotations

import gc
import logging
import sys
import threading
from typing import Protocol

import grpc

from harvestplan.errors import HarvestPlanError
from harvestplan.service import DEFAULT_SERVER, SERVERS
from harvestplan.service.auth import TokenInterceptor
from harvestplan.service.journal import Journal
from harvestplan.service.proto import harvestplan_pb2_grpc as pb_grpc
from harvestplan.service.server import SWITCH_INTERVAL_S, Limits, PlannerService

log = logging.getLogger(__name__)

__all__ = ["DEFAULT_SERVER", "SERVERS", "Serving", "build_server"]


class Serving(Protocol):
    """What ``build_server`` returns to start and stop: :class:`grpc.Server`, or the grpc.aio server's wrapper."""

    def start(self) -> None:
        """Start serving."""

    def stop(self, grace: float | None) -> threading.Event:
        """Stop (calls in flight get ``grace`` seconds); the event is set once stopped."""


def _warm_then_freeze(service: PlannerService, planners: tuple[str, ...], freeze: bool) -> None:
    """Warm ``planners``; then (``freeze``) collect once and move every object alive into the collector's
    permanent generation (``gc.freeze``): a full collection then no longer walks the ~400 000 objects of
    PyTorch, numba and the planners (213 ms, measured: a stall of every session at once), only what
    sessions made since."""
    try:
        service.warm(planners)
        if freeze:
            gc.collect()
            gc.freeze()
            log.info("garbage collector: %d objects frozen", gc.get_freeze_count())
    finally:
        service.warm_done.set()


def build_server(address: str, journal: Journal, *, token: str | None = None, tls: tuple[bytes, bytes] | None = None,
                 limits: Limits | None = None, max_workers: int | None = None,
                 warm: tuple[str, ...] = (), settle: bool = False,
                 shard: tuple[int, tuple[str, ...]] | None = None, server: str = DEFAULT_SERVER,
                 ) -> tuple[Serving, PlannerService, int]:
    """A started-ready gRPC server (call ``.start()``); returns it, its servicer and the bound port.

    Args:
        address: ``host:port`` (port 0 picks a free one).
        journal: The session journal (its open sessions are resumed here).
        token: Required bearer token (None: no token, for loopback only).
        tls: ``(certificate chain PEM, private key PEM)`` to serve TLS.
        limits: Session limits.
        max_workers: Threads serving calls (``sync``; default: one per open session allowed, plus 4).
        warm: Planners to warm up in a background thread from now on (see the module docstring).
        settle: This process is the server's own (``harvestplan serve``): shorten the interpreter's thread
            switch interval and, after the warm-up, freeze the garbage collector's view of what is loaded
            (see :func:`_warm_then_freeze`). Process-wide, so off for a server inside another program.
        shard: This server is one worker of several: see :class:`PlannerService`.
        server: One of :data:`SERVERS`.

    Raises:
        HarvestPlanError: ``server`` is not one of :data:`SERVERS`, or ``address`` cannot be listened on.
    """
    if server not in SERVERS:
        raise HarvestPlanError(f"unknown server {server!r}; choose one of {', '.join(SERVERS)}")
    service = PlannerService(journal, limits, shard)
    service.resume()
    if settle:
        sys.setswitchinterval(SWITCH_INTERVAL_S)
    if warm or settle:
        threading.Thread(target=_warm_then_freeze, args=(service, tuple(warm), settle), name="warm-up",
                         daemon=True).start()
    else:
        service.warm_done.set()
    options = [("grpc.max_receive_message_length", 4 << 20)]
    creds = None if tls is None else grpc.ssl_server_credentials([(tls[1], tls[0])])
    if server == "aio":
        from harvestplan.service.aio import AioServer

        aio = AioServer(service, address, token=token, credentials=creds, options=options)
        return aio, service, aio.port
    from concurrent.futures import ThreadPoolExecutor

    max_workers = service.limits.max_sessions + 4 if max_workers is None else max_workers
    interceptors = [TokenInterceptor(token)] if token else []
    pool = grpc.server(ThreadPoolExecutor(max_workers=max_workers), interceptors=interceptors, options=options)
    pb_grpc.add_PlannerServicer_to_server(service, pool)
    port = pool.add_insecure_port(address) if creds is None else pool.add_secure_port(address, creds)
    if port == 0:
        raise HarvestPlanError(f"cannot listen on {address}; is the port free and the host this machine's?")
    return pool, service, port
