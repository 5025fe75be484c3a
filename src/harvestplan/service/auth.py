"""The bearer token every call of the planning service must carry (gRPC server interceptors: sync and grpc.aio)."""

from __future__ import annotations

import hmac
from collections.abc import Awaitable, Callable
from typing import Any

import grpc

DENIED = "missing or wrong token (metadata authorization: Bearer ...)"


def _expected(token: str) -> bytes:
    return f"Bearer {token}".encode()


def authorised(expected: bytes, handler_call_details: grpc.HandlerCallDetails) -> bool:
    """Whether the call's ``authorization`` metadata is ``expected`` (compared in constant time)."""
    got = dict(handler_call_details.invocation_metadata or ()).get("authorization", "")
    return hmac.compare_digest(str(got).encode(), expected)


def _is_stream(handler_call_details: grpc.HandlerCallDetails) -> bool:
    return str(handler_call_details.method).endswith("/Play")


class TokenInterceptor(grpc.ServerInterceptor):
    """Refuse calls without ``authorization: Bearer <token>`` metadata (UNAUTHENTICATED); the sync server's."""

    def __init__(self, token: str) -> None:
        self._expected = _expected(token)

        def deny(request: Any, context: grpc.ServicerContext) -> None:
            context.abort(grpc.StatusCode.UNAUTHENTICATED, DENIED)

        def deny_stream(requests: Any, context: grpc.ServicerContext) -> Any:
            deny(None, context)
            yield from ()

        self._deny = grpc.unary_unary_rpc_method_handler(deny)
        self._deny_stream = grpc.stream_stream_rpc_method_handler(deny_stream)

    def intercept_service(self, continuation: Callable, handler_call_details: grpc.HandlerCallDetails) -> Any:
        if authorised(self._expected, handler_call_details):
            return continuation(handler_call_details)
        return self._deny_stream if _is_stream(handler_call_details) else self._deny


class AioTokenInterceptor(grpc.aio.ServerInterceptor):
    """:class:`TokenInterceptor` for the grpc.aio server."""

    def __init__(self, token: str) -> None:
        self._expected = _expected(token)

        async def deny(request: Any, context: grpc.aio.ServicerContext) -> None:
            await context.abort(grpc.StatusCode.UNAUTHENTICATED, DENIED)

        self._deny = grpc.unary_unary_rpc_method_handler(deny)
        self._deny_stream = grpc.stream_stream_rpc_method_handler(deny)

    async def intercept_service(self, continuation: Callable[[grpc.HandlerCallDetails], Awaitable[Any]],
                                handler_call_details: grpc.HandlerCallDetails) -> Any:
        if authorised(self._expected, handler_call_details):
            return await continuation(handler_call_details)
        return self._deny_stream if _is_stream(handler_call_details) else self._deny
