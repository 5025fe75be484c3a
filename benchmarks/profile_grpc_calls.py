"""CPU of one gRPC round trip in Python on this machine, client and server side, unary against a bidi stream.

Run:  python benchmarks/profile_grpc_calls.py [--calls 3000] [--server sync aio]

A server in a child process (grpcio's thread-pool server, or grpc.aio's: ``--server``; the switch
interval of ``serve``) echoes
200-byte messages through a generic handler (no protobuf, no work): a unary method and a
bidirectional stream. The client sends ``--calls`` of each, one at a time, with the service's
metadata; the client's CPU is ``time.process_time``, the server's from ``/proc``. This is the
floor gRPC's Python layer puts under every event of the planning service, besides the handler's
own work (``profile_service_burst.py``). A profile, not a benchmark of record.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing as mp
import os
import queue
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import grpc


def _same(b: bytes) -> bytes:
    return b


def _serve(ports: mp.Queue, kind: str) -> None:
    sys.setswitchinterval(0.0002)
    if kind == "aio":
        asyncio.run(_serve_aio(ports))
        return

    def unary(req: bytes, ctx: grpc.ServicerContext) -> bytes:
        return req

    def stream(it, ctx: grpc.ServicerContext):  # noqa: ANN001, ANN202
        yield from it

    handler = grpc.method_handlers_generic_handler("t.T", {
        "U": grpc.unary_unary_rpc_method_handler(unary, _same, _same),
        "S": grpc.stream_stream_rpc_method_handler(stream, _same, _same)})
    server = grpc.server(ThreadPoolExecutor(max_workers=30))
    server.add_generic_rpc_handlers((handler,))
    ports.put((server.add_insecure_port("127.0.0.1:0"), os.getpid()))
    server.start()
    server.wait_for_termination()


async def _serve_aio(ports: mp.Queue) -> None:
    async def unary(req: bytes, ctx: grpc.aio.ServicerContext) -> bytes:
        return req

    async def stream(it, ctx: grpc.aio.ServicerContext):  # noqa: ANN001, ANN202
        async for x in it:
            yield x

    handler = grpc.method_handlers_generic_handler("t.T", {
        "U": grpc.unary_unary_rpc_method_handler(unary, _same, _same),
        "S": grpc.stream_stream_rpc_method_handler(stream, _same, _same)})
    server = grpc.aio.server()
    server.add_generic_rpc_handlers((handler,))
    ports.put((server.add_insecure_port("127.0.0.1:0"), os.getpid()))
    await server.start()
    await server.wait_for_termination()


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    """For each server: warm up, then time unary calls and stream messages twice each; print microseconds per round
    trip."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--server", nargs="+", default=["sync"], choices=["sync", "aio"])
    args = ap.parse_args()
    print("| server | path | client CPU (us) | server CPU (us) | wall (us) |\n|---|---|---|---|---|")
    for kind in args.server:
        profile(kind, args.calls)


def profile(kind: str, n: int) -> None:
    """The rows of one server (see :func:`main`)."""
    ports: mp.Queue = mp.Queue()
    proc = mp.Process(target=_serve, args=(ports, kind), daemon=True)
    proc.start()
    port, pid = ports.get(timeout=60)
    ch = grpc.insecure_channel(f"127.0.0.1:{port}")
    unary = ch.unary_unary("/t.T/U", request_serializer=_same, response_deserializer=_same)
    stream = ch.stream_stream("/t.T/S", request_serializer=_same, response_deserializer=_same)
    md, payload = (("authorization", "Bearer x"),), b"x" * 200
    for _ in range(200):
        unary(payload, metadata=md, timeout=10, wait_for_ready=True)
    for _ in range(2):
        c0, s0, t0 = time.process_time(), _cpu_s(pid), time.perf_counter()
        for _ in range(n):
            unary(payload, metadata=md, timeout=10, wait_for_ready=True)
        print(f"| {kind} | unary call | {(time.process_time() - c0) / n * 1e6:.0f} | {(_cpu_s(pid) - s0) / n * 1e6:.0f} | "
              f"{(time.perf_counter() - t0) / n * 1e6:.0f} |", flush=True)
        outbox: queue.Queue = queue.Queue()
        replies = stream(iter(outbox.get, None), metadata=md)
        outbox.put(payload)
        next(replies)
        c0, s0, t0 = time.process_time(), _cpu_s(pid), time.perf_counter()
        for _ in range(n):
            outbox.put(payload)
            next(replies)
        print(f"| {kind} | stream message | {(time.process_time() - c0) / n * 1e6:.0f} | "
              f"{(_cpu_s(pid) - s0) / n * 1e6:.0f} | {(time.perf_counter() - t0) / n * 1e6:.0f} |", flush=True)
        outbox.put(None)
        for _ in replies:
            pass
    ch.close()
    proc.terminate()
    proc.join()


if __name__ == "__main__":
    main()
