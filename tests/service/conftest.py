"""Fixtures for the service tests: servers on loopback only (in a thread, or a child process)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("grpc", reason="the service needs the [service] extra (grpcio, protobuf)")

from harvestplan.service.journal import Journal  # noqa: E402
from harvestplan.service.server import Limits  # noqa: E402
from harvestplan.service.serving import SERVERS, build_server  # noqa: E402

TOKEN = "test-token"


@pytest.fixture(params=SERVERS)
def server_kind(request) -> str:
    """Each gRPC server ``serve --server`` offers (sync, aio): the tests that take it run on both."""
    return str(request.param)


@pytest.fixture()
def live_scene(paper):
    """A 30-fruit dynamic scene with late detections and 1 cm position noise."""
    import numpy as np

    from harvestplan.online.robot import robot_scene
    from harvestplan.scene.generators import uniform_scene, with_retries

    base = with_retries(uniform_scene(paper, 30, np.random.default_rng(3)), np.random.default_rng(4), 0.3)
    return robot_scene(base, 3, late_fraction=0.3, late_horizon_s=80.0, noise_m=0.01)


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Served:
    """A server (``server``: one of SERVERS) in this process on 127.0.0.1."""

    def __init__(self, journal_path: Path, port: int = 0, limits: Limits | None = None, server: str = "sync",
                 **kw: object) -> None:
        self.journal = Journal(journal_path)
        self.server, self.service, self.port = build_server(f"127.0.0.1:{port}", self.journal, token=TOKEN,
                                                            limits=limits, server=server, **kw)
        self.server.start()
        self.address = f"127.0.0.1:{self.port}"

    def stop(self) -> None:
        self.server.stop(0).wait()
        self.journal.close()


@pytest.fixture()
def served(tmp_path, server_kind):
    """A token-protected server in this process (each kind of server in turn), stopped after the test."""
    s = Served(tmp_path / "journal.sqlite", server=server_kind)
    yield s
    s.stop()


def free_ports(n: int) -> int:
    """The first of ``n`` consecutive free TCP ports on 127.0.0.1 (``serve --workers n`` from it)."""
    for _ in range(100):
        first = free_port()
        try:
            for k in range(1, n):
                with socket.socket() as s:
                    s.bind(("127.0.0.1", first + k))
        except OSError:
            continue
        return first
    raise RuntimeError(f"no {n} consecutive free ports")


def spawn_server(journal: Path, port: int, ready: Path, *extra: str, new_group: bool = False) -> subprocess.Popen:
    """``harvestplan serve`` in a child process on 127.0.0.1:port; returns once it serves (60 s at most).

    ``new_group``: in a process group of its own (``os.killpg`` reaches its workers too).
    """
    ready.unlink(missing_ok=True)
    proc = subprocess.Popen([sys.executable, "-m", "harvestplan.cli.main", "serve", "--address", f"127.0.0.1:{port}",
                             "--journal", str(journal), "--token", TOKEN, "--ready-file", str(ready), "--warm", "greedy",
                             *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=new_group)
    deadline = time.monotonic() + 60
    while not ready.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"server did not start: {proc.stderr.read().decode()[-2000:]}")
        time.sleep(0.05)
    json.loads(ready.read_text())
    return proc
