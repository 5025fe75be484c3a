"""The body of ``harvestplan serve``: one server (:func:`serve_one`), or K worker processes (:func:`supervise`).

See :mod:`harvestplan.service.workers` for how sessions are spread over workers and found again.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

from harvestplan.cli.common import console, emit_json
from harvestplan.errors import HarvestPlanError
from harvestplan.util.files import atomic_write_text


@dataclass(frozen=True)
class ServeOptions:
    """``serve``'s options, checked."""

    address: str
    journal: Path
    token: str | None
    tls_cert: Path | None
    tls_key: Path | None
    http_port: int
    max_sessions: int
    max_fruits: int
    max_events: int
    rate: float
    concurrent_events: int
    detect_slack_ms: float
    threads: int
    warm: tuple[str, ...]
    ready_file: Path | None
    json_out: bool
    advertise_host: str | None = None
    server: str = "sync"

    def host_port(self) -> tuple[str, int]:
        host, _, port = self.address.rpartition(":")
        if not host or not port.isdigit():
            raise HarvestPlanError(f"--address {self.address!r} is not host:port; give e.g. 127.0.0.1:50051")
        return host, int(port)


def _read_bytes(path: Path, what: str) -> bytes:
    if not path.is_file():
        raise HarvestPlanError(f"{what} file {path} not found")
    return path.read_bytes()


def _stop_event() -> threading.Event:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def _announce(opts: ServeOptions, record: dict) -> None:
    if opts.json_out:
        emit_json("serve-ready", record)
        sys.stdout.flush()
    if opts.ready_file is not None:
        atomic_write_text(opts.ready_file, json.dumps(record))


def _shard_of(worker_of: str | None) -> tuple[tuple[int, tuple[str, ...]] | None, list[str]]:
    """``--worker-of 'k;addr,addr;view,view'`` as (shard, the other workers' view URLs: worker 0 only)."""
    if worker_of is None:
        return None, []
    k, addresses, views = worker_of.split(";")
    index, views_list = int(k), [v for v in views.split(",") if v]
    return (index, tuple(addresses.split(","))), (views_list[1:] if index == 0 else [])


def serve_one(opts: ServeOptions, worker_of: str | None = None) -> None:
    """One server process (a worker of several when ``worker_of`` is given) until SIGINT/SIGTERM."""
    from harvestplan.service.journal import Journal
    from harvestplan.service.server import Limits
    from harvestplan.service.serving import build_server
    from harvestplan.service.web import start_view

    host, _ = opts.host_port()
    shard, peer_views = _shard_of(worker_of)
    name = "" if shard is None else f"worker {shard[0]}: "
    tls = None if opts.tls_cert is None or opts.tls_key is None else (
        _read_bytes(opts.tls_cert, "certificate"), _read_bytes(opts.tls_key, "key"))
    if host not in ("127.0.0.1", "localhost", "[::1]") and opts.token is None and (shard is None or shard[0] == 0):
        console.print("warning: serving beyond loopback without --token; anyone who reaches the port can plan")
    limits = Limits(max_sessions=opts.max_sessions, max_fruits=opts.max_fruits, max_events=opts.max_events,
                    rate_per_s=opts.rate, burst=int(max(opts.rate * 2, 1)), concurrent_events=opts.concurrent_events,
                    detect_slack_s=opts.detect_slack_ms / 1e3)
    try:
        jr = Journal(opts.journal)
    except sqlite3.Error as exc:
        raise HarvestPlanError(f"cannot open the journal {opts.journal}: {exc}; check the path and its folder") from None
    try:
        server, service, port = build_server(opts.address, jr, token=opts.token, tls=tls, limits=limits,
                                             max_workers=opts.threads or None, warm=opts.warm, settle=True, shard=shard,
                                             server=opts.server)
    except RuntimeError as exc:
        raise HarvestPlanError(f"cannot listen on {opts.address}: {exc}; choose another --address") from None
    view_port = -1
    if opts.http_port >= 0:
        try:
            view = start_view(service, host.strip("[]"), opts.http_port, opts.token, peers=peer_views)
        except OSError as exc:
            raise HarvestPlanError(f"cannot serve the live view on port {opts.http_port}: {exc}; choose another "
                                   "--http-port (or -1 for none)") from None
        view_port = int(view.server_address[1])
    server.start()
    stop = _stop_event()
    _announce(opts, {"grpc_port": port, "http_port": view_port, "sessions_resumed": len(service.hosted),
                     "pid": os.getpid(), "server": opts.server})
    console.print(f"{name}serving gRPC ({opts.server} server) on {host}:{port} ({len(service.hosted)} sessions resumed "
                  f"from {opts.journal})"
                  + (f", live view on http://{host}:{view_port}/" if view_port >= 0 else ""))
    stop.wait()
    server.stop(grace=2).wait()
    jr.close()
    console.print(f"{name}stopped")


def _worker_args(opts: ServeOptions, host: str, grpc_port: int, http_port: int, journal: Path, ready: Path,
                 worker_of: str) -> list[str]:
    args = ["--address", f"{host}:{grpc_port}", "--journal", str(journal), "--http-port", str(http_port),
            "--max-sessions", str(opts.max_sessions), "--max-fruits", str(opts.max_fruits),
            "--max-events", str(opts.max_events), "--rate", repr(opts.rate),
            "--concurrent-events", str(opts.concurrent_events), "--detect-slack-ms", repr(opts.detect_slack_ms),
            "--threads", str(opts.threads), "--warm", ",".join(opts.warm) or "none", "--ready-file", str(ready),
            "--server", opts.server, "--worker-of", worker_of]
    if opts.tls_cert is not None and opts.tls_key is not None:
        args += ["--tls-cert", str(opts.tls_cert), "--tls-key", str(opts.tls_key)]
    return args


def supervise(opts: ServeOptions, workers: int) -> None:
    """Start ``workers`` worker processes, report their ports, stop them all on SIGINT/SIGTERM or when one dies."""
    from harvestplan.service.workers import read_ready, spawn_workers, stop_workers, watch_workers, worker_journal, worker_ports

    host, port = opts.host_port()
    if opts.tls_cert is not None:
        _read_bytes(opts.tls_cert, "certificate")
    if opts.tls_key is not None:
        _read_bytes(opts.tls_key, "key")
    wildcard = host.strip("[]") in ("0.0.0.0", "::")
    advertised = opts.advertise_host or host
    if advertised.strip("[]") in ("0.0.0.0", "::"):
        raise HarvestPlanError(f"--workers on {host} needs --advertise-host: the name or address clients reach this "
                               "machine by (redirects name it)")
    grpc_ports = worker_ports(host.strip("[]"), port, workers)
    http_ports = [-1] * workers if opts.http_port < 0 else worker_ports(host.strip("[]"), opts.http_port, workers)
    addresses = ",".join(f"{advertised}:{p}" for p in grpc_ports)
    view_host = "127.0.0.1" if wildcard else host  # worker 0 asks the other views on this machine
    views = ",".join(f"http://{view_host}:{p}" for p in http_ports if p >= 0)
    if opts.token is not None:  # the token reaches the workers in their environment, not on their command line
        os.environ["HARVESTPLAN_TOKEN"] = opts.token
    stop = _stop_event()
    with tempfile.TemporaryDirectory(prefix="harvestplan-serve-") as tmp:
        ready = [Path(tmp) / f"ready-{k}.json" for k in range(workers)]
        args = [_worker_args(opts, host, grpc_ports[k], http_ports[k], worker_journal(opts.journal, k, workers),
                             ready[k], f"{k};{addresses};{views}") for k in range(workers)]
        procs = spawn_workers(args, ready)
        got = read_ready(ready)
        _announce(opts, {"grpc_port": got[0]["grpc_port"], "http_port": got[0]["http_port"],
                         "sessions_resumed": sum(g["sessions_resumed"] for g in got), "pid": os.getpid(),
                         "server": opts.server, "workers": got})
        console.print(f"serving {workers} workers on {host}, ports {', '.join(map(str, grpc_ports))} "
                      f"(clients connect to {advertised}:{grpc_ports[0]} and are redirected)")
        died = watch_workers(procs, stop)
        stop_workers(procs)
    if died is not None:
        raise HarvestPlanError(f"worker {died} exited (status {procs[died].returncode}); all workers were stopped: "
                               "start serve again (the journals resume every session)")
    console.print("stopped")
