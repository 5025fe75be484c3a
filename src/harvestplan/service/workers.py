"""Several server processes behind one address (``harvestplan serve --workers K``).

One interpreter bounds a server: a start burst of 20 robots is ~55 ms of one server's
interpreter (docs/benchmarks.md, session 7). ``--workers K`` runs K full servers (processes),
each with its own port, journal and live view, and shards the sessions over them by id:

* **Which worker owns a session** is a function of its id alone: :func:`owner`. An id ending in
  ``.w<N>`` (``row3.w1``) is pinned to worker N mod K, for a controller that balances its robots
  itself (like a hash tag of Redis Cluster); any other id goes by a hash of it (BLAKE2b, modulo K:
  even on average, not per handful: 20 ids can split 8/12). No table to keep, nothing to lose in a crash: after a restart (with the same K) a
  robot reconnecting with its id reaches the same worker and that worker's journal resumes it.
  Any worker answers it; a worker refuses, at start, a journal holding an open session it does not
  own (a restart with another K), naming the fix.
* **Finding the worker**: a controller knows one address, worker 0's (``--address``). A
  ``CreateSession`` for a session another worker owns creates nothing and answers
  ``SessionInfo.redirect = "host:port"`` of the owner (a field added to the published .proto;
  an old client ignores it and gets NOT_FOUND, naming the owner, on its first event). The client
  sends ``CreateSession`` again there and every later call of the session goes there directly:
  no proxy hop on a decision. This is the pattern of gRPC services that shard by key and
  let the client connect to the shard (the redirect of Redis Cluster's MOVED, Vitess's keyspace
  shards); a front proxy would add one hop and one more interpreter to every Next.
* **Addresses**: worker k listens on ``host:(port + k)``, its live view on ``http_port + k``
  (port 0: a free port each, chosen before the workers start). Journal of worker k:
  ``JOURNAL`` with ``.wk`` before its suffix (``sessions.sqlite`` -> ``sessions.w0.sqlite``).
* **The supervisor** (the ``serve`` process itself) starts the K workers, waits until each serves,
  then reports (``--json``, ``--ready-file``) worker 0's ports plus every worker's; SIGINT/SIGTERM
  stop them all; if one worker dies, the others are stopped and ``serve`` exits with an error (a service
  manager restarts the whole server, and the journals resume every session). A worker dies with
  its supervisor (``PR_SET_PDEATHSIG`` on Linux), so a SIGKILL of the supervisor leaves no orphan.
  Each worker is a session of its own (``setsid``), so with the kernel's autogroups it gets the CPU
  share a separate server would, not a K-th of one (docs/benchmarks.md, session 7, round 2).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import logging
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from harvestplan.errors import HarvestPlanError

log = logging.getLogger(__name__)

__all__ = ["owner", "spawn_workers", "stop_workers", "worker_journal", "worker_ports"]


_PIN = re.compile(r"\.w(\d{1,6})$")


def owner(session_id: str, workers: int) -> int:
    """The worker (0 .. workers-1) that owns ``session_id``: N mod ``workers`` for an id ending in ``.wN``, else
    BLAKE2b (8 bytes) of its UTF-8 bytes modulo ``workers``."""
    workers = max(1, workers)
    pin = _PIN.search(session_id)
    if pin is not None:
        return int(pin.group(1)) % workers
    return int.from_bytes(hashlib.blake2b(session_id.encode(), digest_size=8).digest(), "big") % workers


def worker_journal(journal: Path, index: int, workers: int) -> Path:
    """Worker ``index``'s journal: ``journal`` itself with one worker, else ``NAME.w<index>SUFFIX``."""
    return journal if workers <= 1 else journal.with_name(f"{journal.stem}.w{index}{journal.suffix}")


def _free_port(host: str) -> int:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def worker_ports(host: str, port: int, workers: int) -> list[int]:
    """``port + k`` for each worker k, or a free port each when ``port`` is 0."""
    if port == 0:
        return [_free_port(host) for _ in range(workers)]
    if port + workers - 1 > 65535:
        raise HarvestPlanError(f"--workers {workers} from port {port} runs past 65535; choose a lower --address port")
    return [port + k for k in range(workers)]


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def spawn_workers(args: list[list[str]], ready_files: list[Path], timeout_s: float = 300.0) -> list[subprocess.Popen]:
    """Start one ``harvestplan serve`` per argument list; return once each wrote its ready file.

    Raises:
        HarvestPlanError: A worker exited or did not serve within ``timeout_s`` (the others are stopped).
    """
    procs: list[subprocess.Popen] = []
    for a in args:
        procs.append(subprocess.Popen([sys.executable, "-m", "harvestplan.cli.main", "serve", *a],
                                      stdin=subprocess.DEVNULL, start_new_session=True,
                                      preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None))
    deadline = time.monotonic() + timeout_s
    for k, (p, ready) in enumerate(zip(procs, ready_files)):
        while not ready.exists():
            if p.poll() is not None or time.monotonic() > deadline:
                stop_workers(procs)
                raise HarvestPlanError(f"worker {k} did not start (exit status {p.returncode}); see its messages above")
            time.sleep(0.05)
    return procs


def read_ready(ready_files: list[Path]) -> list[dict[str, int]]:
    """Each worker's ``{grpc_port, http_port, sessions_resumed, pid, server}``."""
    return [json.loads(r.read_text()) for r in ready_files]


def stop_workers(procs: list[subprocess.Popen], grace_s: float = 10.0) -> None:
    """SIGTERM every worker still running, then SIGKILL those still there after ``grace_s``."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    deadline = time.monotonic() + grace_s
    for p in procs:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def watch_workers(procs: list[subprocess.Popen], stop: threading.Event) -> int | None:
    """Wait until ``stop`` is set (returns None) or a worker exits (returns its index)."""
    while not stop.wait(0.2):
        for k, p in enumerate(procs):
            if p.poll() is not None:
                return k
    return None
