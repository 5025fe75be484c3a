"""Faults and load over loopback: SIGKILL of the server mid-session, 20 concurrent robots."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from harvestplan.online.robot import LocalClient, play, robot_scene
from harvestplan.online.session import OnlineSession
from harvestplan.scene.generators import uniform_scene, with_retries
from harvestplan.service.client import ServiceClient
from harvestplan.service.journal import Journal

from .conftest import TOKEN, free_port, spawn_server


def _scene(paper, n: int, seed: int):
    base = with_retries(uniform_scene(paper, n, np.random.default_rng(seed)), np.random.default_rng([seed, 1]), 0.2)
    return robot_scene(base, seed, late_fraction=0.2, late_horizon_s=150.0)


@pytest.mark.parametrize("stream", [False, True], ids=["unary", "stream"])
def test_sigkill_and_restart_lose_and_repeat_no_pick(tmp_path, paper, stream, server_kind):
    """SIGKILL in the middle of a 100-fruit dynamic session, restart: every pick once, the same run (unary or Play;
    either server)."""
    scene = _scene(paper, 100, 21)
    local = play(LocalClient(OnlineSession(paper, "greedy", seed=5)), paper, scene)
    port, journal, ready = free_port(), tmp_path / "fault.sqlite", tmp_path / "ready.json"
    procs = [spawn_server(journal, port, ready, "--http-port", "-1", "--server", server_kind)]
    client = ServiceClient(f"127.0.0.1:{port}", "fault", token=TOKEN, retry_s=120, stream=stream)
    client.create(seed=5)
    killed_at: list[int] = []

    def killer() -> None:  # kill while the robot is busy, then start a fresh server on the journal
        deadline = time.monotonic() + 120
        while client.seq < 150 and time.monotonic() < deadline:
            time.sleep(0.001)
        killed_at.append(client.seq)
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].wait(10)
        procs.append(spawn_server(journal, port, ready, "--http-port", "-1", "--server", server_kind))

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    try:
        remote = play(client, paper, scene)
        t.join(60)
        state = client.state()
    finally:
        for p in procs:
            p.kill()
            p.wait(10)
    assert killed_at and killed_at[0] < client.seq and client.retries > 0  # killed mid-session
    assert remote.picks == local.picks and remote.result.makespan_s == local.result.makespan_s
    picked = [f for f, _, _, ok in remote.picks if ok]
    assert len(picked) == len(set(picked)) == remote.result.picked  # none lost, none twice
    assert state.picked == remote.result.picked and state.last_seq == client.seq
    seqs = [e[0] for e in Journal(journal).events("fault")]
    assert seqs == list(range(1, client.seq + 1))


def test_twenty_concurrent_robots_all_finish(tmp_path, paper, server_kind):
    """20 robots at once on one server (either kind): each session finishes with its in-process run."""
    scenes = [_scene(paper, 20, 100 + i) for i in range(20)]
    local = [play(LocalClient(OnlineSession(paper, "greedy", seed=i)), paper, sc) for i, sc in enumerate(scenes)]
    port = free_port()
    proc = spawn_server(tmp_path / "load.sqlite", port, tmp_path / "ready.json", "--http-port", "-1",
                        "--server", server_kind)
    results: dict[int, object] = {}

    def robot(i: int) -> None:
        c = ServiceClient(f"127.0.0.1:{port}", f"load-{i}", token=TOKEN, retry_s=60)
        c.create(seed=i)
        results[i] = play(c, paper, scenes[i])
        c.close()

    threads = [threading.Thread(target=robot, args=(i,), daemon=True) for i in range(20)]
    try:
        for th in threads:
            th.start()
        for th in threads:
            th.join(120)
    finally:
        proc.kill()
        proc.wait(10)
    assert sorted(results) == list(range(20))
    for i in range(20):
        assert results[i].picks == local[i].picks and results[i].result.makespan_s == local[i].result.makespan_s
