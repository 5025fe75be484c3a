"""The planning service: online sessions over gRPC, journalled in SQLite (``harvestplan serve``).

Needs the ``[service]`` extra (grpcio, protobuf). The schema is ``proto/harvestplan.proto``
(package ``harvestplan.v1``); docs/online.md tells a controller how to connect.
"""

from __future__ import annotations

SERVERS = ("sync", "aio")
"""The gRPC servers :func:`~harvestplan.service.serving.build_server` (``serve --server``) can run: ``sync``,
gRPC's thread-pool server (every call on a pool thread), and ``aio``, grpc.aio's (every call a coroutine of one
event loop, the handlers inline; :mod:`harvestplan.service.aio`). Defined here, without gRPC, for the CLI."""

DEFAULT_SERVER = "sync"
"""The server ``serve`` runs without ``--server`` (docs/benchmarks.md, session 10, says why)."""

__all__ = ["DEFAULT_SERVER", "SERVERS"]
