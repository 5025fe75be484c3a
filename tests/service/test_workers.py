"""``serve --workers K``: sessions spread over worker processes by id, redirects, restart of all of them."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path
from urllib.request import urlopen

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.online.robot import LocalClient, play, robot_scene
from harvestplan.online.session import OnlineSession
from harvestplan.scene.generators import uniform_scene, with_retries
from harvestplan.service.client import ServiceClient, ServiceError
from harvestplan.service.journal import Journal
from harvestplan.service.server import PlannerService
from harvestplan.service.workers import owner, worker_journal

from .conftest import TOKEN, free_ports, spawn_server


def _scene(paper, n: int, seed: int):
    base = with_retries(uniform_scene(paper, n, np.random.default_rng(seed)), np.random.default_rng([seed, 1]), 0.2)
    return robot_scene(base, seed, late_fraction=0.2, late_horizon_s=150.0)


def _wait_gone(pid: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    raise AssertionError(f"worker {pid} outlived its supervisor")


def test_owner_pins_and_hashes_stably():
    """An id ending in .wN goes to worker N mod K; any other id to the same worker every time, all workers used."""
    assert [owner(f"robot.w{n}", 3) for n in range(5)] == [0, 1, 2, 0, 1]
    assert owner("anything", 1) == 0
    ids = [f"robot-{i}" for i in range(200)]
    got = [owner(i, 2) for i in ids]
    assert got == [owner(i, 2) for i in ids] and 60 < sum(got) < 140
    assert worker_journal(Path("a/s.sqlite"), 1, 2).name == "s.w1.sqlite"


def test_restart_with_other_worker_count_is_refused(tmp_path):
    """A worker's journal holding an open session another worker owns (another --workers) refuses to resume."""
    jr = Journal(tmp_path / "j.sqlite")
    jr.create("x.w1", {"robot": "paper"})
    with pytest.raises(HarvestPlanError, match="--workers"):
        PlannerService(jr, shard=(0, ("127.0.0.1:1", "127.0.0.1:2"))).resume()
    jr.close()


def test_two_workers_serve_sessions_like_in_process(tmp_path, paper, server_kind):
    """--workers 2 (either server): sessions land on both workers (redirected), finish as in process; worker 0's view
    lists all."""
    scenes = {sid: _scene(paper, 25, 40 + i) for i, sid in enumerate(("e2e.w0", "e2e.w1", "e2e-hashed"))}
    local = {sid: play(LocalClient(OnlineSession(paper, "greedy", seed=i)), paper, sc)
             for i, (sid, sc) in enumerate(scenes.items())}
    port, http = free_ports(2), free_ports(2)
    proc = spawn_server(tmp_path / "s.sqlite", port, tmp_path / "ready.json", "--workers", "2", "--http-port", str(http),
                        "--server", server_kind)
    results, addresses = {}, {}
    try:
        for i, (sid, sc) in enumerate(scenes.items()):
            c = ServiceClient(f"127.0.0.1:{port}", sid, token=TOKEN)
            c.create(seed=i)
            addresses[sid] = c.address
            results[sid] = play(c, paper, sc)
        with urlopen(f"http://127.0.0.1:{http}/api/sessions?token={TOKEN}", timeout=10) as r:
            listed = {v["session_id"]: v["counts"]["picked"] for v in json.loads(r.read())}
        ready = json.loads((tmp_path / "ready.json").read_text())
        with pytest.raises(ServiceError, match="UNAUTHENTICATED"):  # the token guards every worker
            ServiceClient(f"127.0.0.1:{port + 1}", "e2e.w1", retry_s=0).state()
    finally:
        proc.terminate()
        proc.wait(30)
    assert addresses["e2e.w0"] == f"127.0.0.1:{port}" and addresses["e2e.w1"] == f"127.0.0.1:{port + 1}"
    assert [w["grpc_port"] for w in ready["workers"]] == [port, port + 1]
    assert [w["server"] for w in ready["workers"]] == [server_kind] * 2 and ready["server"] == server_kind
    for sid in scenes:
        assert results[sid].picks == local[sid].picks and results[sid].result.makespan_s == local[sid].result.makespan_s
        assert listed[sid] == results[sid].result.picked
    for k in (0, 1):
        assert {s for s, _, _ in Journal(tmp_path / f"s.w{k}.sqlite").sessions(open_only=False)} == {
            sid for sid in scenes if owner(sid, 2) == k}


def test_sigkill_of_all_workers_and_restart_lose_and_repeat_no_pick(tmp_path, paper):
    """SIGKILL of the whole --workers 2 server mid-session, restart: both sessions resume, every pick once."""
    scenes = {"kill.w0": _scene(paper, 40, 61), "kill.w1": _scene(paper, 100, 62)}
    local = {sid: play(LocalClient(OnlineSession(paper, "greedy", seed=i)), paper, sc)
             for i, (sid, sc) in enumerate(scenes.items())}
    port, journal, ready = free_ports(2), tmp_path / "k.sqlite", tmp_path / "ready.json"
    procs = [spawn_server(journal, port, ready, "--workers", "2", "--http-port", "-1", new_group=True)]
    # a call waits for a ready server up to call_timeout_s (wait_for_ready), then is resent: a short one makes
    # the outage show in the client's retries whether or not a call was in flight at the kill
    clients = {sid: ServiceClient(f"127.0.0.1:{port}", sid, token=TOKEN, retry_s=120, call_timeout_s=2.0)
               for sid in scenes}
    for i, c in enumerate(clients.values()):
        c.create(seed=i)
    results: dict[str, object] = {}
    killed_at: list[int] = []

    def robot(sid: str) -> None:
        results[sid] = play(clients[sid], paper, scenes[sid])

    threads = [threading.Thread(target=robot, args=(sid,), daemon=True) for sid in scenes]
    for th in threads:
        th.start()
    try:
        deadline = time.monotonic() + 120
        while clients["kill.w1"].seq < 150 and time.monotonic() < deadline:
            time.sleep(0.001)
        killed_at.append(clients["kill.w1"].seq)
        retries_at_kill = clients["kill.w1"].retries
        pids = [procs[0].pid] + [w["pid"] for w in json.loads(ready.read_text())["workers"]]
        for pid in pids:  # the supervisor and both workers (each in a session of its own)
            os.kill(pid, signal.SIGKILL)
        procs[0].wait(10)
        deadline = time.monotonic() + 60
        while clients["kill.w1"].retries == retries_at_kill and time.monotonic() < deadline:  # the robot saw it
            time.sleep(0.01)
        procs.append(spawn_server(journal, port, ready, "--workers", "2", "--http-port", "-1", new_group=True))
        for th in threads:
            th.join(120)
        states = {sid: c.state() for sid, c in clients.items()}
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)
        for w in json.loads(ready.read_text())["workers"]:  # the restarted ones die with their supervisor
            _wait_gone(w["pid"])
    assert killed_at[0] < clients["kill.w1"].seq and clients["kill.w1"].retries > retries_at_kill
    for k, (sid, c) in enumerate(clients.items()):
        remote = results[sid]
        assert remote.picks == local[sid].picks and remote.result.makespan_s == local[sid].result.makespan_s
        picked = [f for f, _, _, ok in remote.picks if ok]
        assert len(picked) == len(set(picked)) == remote.result.picked == states[sid].picked
        assert [e[0] for e in Journal(tmp_path / f"k.w{k}.sqlite").events(sid)] == list(range(1, c.seq + 1))
