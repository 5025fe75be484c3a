"""The bearer token every call of the planning service must carry (a gRPC server interceptor)."""

from __future__ import annotations

import hmac
from collections.abc import Callable
from typing import Any

import grpc


class TokenInterceptor(grpc.ServerInterceptor):
    """Refuse calls without ``authorization: Bearer <token>`` metadata (UNAUTHENTICATED)."""

    def __init__(self, token: str) -> None:
        self._expected = f"Bearer {token}".encode()

        def deny(request: Any, context: grpc.ServicerContext) -> None:
            context.abort(grpc.StatusCode.UNAUTHENTICATED, "missing or wrong token (metadata authorization: Bearer ...)")

        def deny_stream(requests: Any, context: grpc.ServicerContext) -> Any:
            deny(None, context)
            yield from ()

        self._deny = grpc.unary_unary_rpc_method_handler(deny)
        self._deny_stream = grpc.stream_stream_rpc_method_handler(deny_stream)

    def intercept_service(self, continuation: Callable, handler_call_details: grpc.HandlerCallDetails) -> Any:
        got = dict(handler_call_details.invocation_metadata or ()).get("authorization", "")
        if hmac.compare_digest(str(got).encode(), self._expected):
            return continuation(handler_call_details)
        return self._deny_stream if handler_call_details.method.endswith("/Play") else self._deny
