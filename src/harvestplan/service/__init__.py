"""The planning service: online sessions over gRPC, journalled in SQLite (``harvestplan serve``).

Needs the ``[service]`` extra (grpcio, protobuf). The schema is ``proto/harvestplan.proto``
(package ``harvestplan.v1``); docs/online.md tells a controller how to connect.
"""

from __future__ import annotations
