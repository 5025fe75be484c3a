"""The load test's robots: N full robot-sim sessions released together against a server (``service_load.py``).

Each robot is the robot of ``harvestplan robot-sim``: :func:`harvestplan.online.robot.play` with a scene, a
seed, a simulator of the true scene, its detections and reports, its own session and its own gRPC channel,
paced at ``speed`` x real time. Two ways to run them (``generator``):

* ``"threads"`` (the default): every robot of a run is a thread of **one** process. Real robot controllers
  run on their own computers, so the load on the server's machine should be the server's; one process
  (one interpreter) for all robots uses at most one core's worth of Python, where 20 robot processes
  competed with the server's workers for both cores. The process's thread switch interval is the server's
  (:data:`harvestplan.service.server.SWITCH_INTERVAL_S`, 0.2 ms): a robot whose answer arrived waits at most
  that long for another robot's thread to let the interpreter go, instead of Python's default 5 ms.
* ``"processes"``: every robot of a run in a process of its own (sessions 3-8's generator): 20 interpreters.

Either way the single baseline (robots one after another) is one process playing in its main thread, so the
baseline is the same measurement for both generators, and the latency is the robot's: from sending ``Next``
to having its answer.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import OnlineSession
from harvestplan.robot.io import paper_robot
from harvestplan.service.client import ServiceClient
from harvestplan.service.server import SWITCH_INTERVAL_S

BURST_S = 0.25  # the server's CPU time is read at the start and this long after it
GENERATORS = ("threads", "processes")

Group = tuple[str, list[tuple[str, int, float]]]  # (server address, robots: (session id, seed, start delay s))


class MarkingClient(ServiceClient):
    """A service client that notes ``(seq, sent, answered)`` (``perf_counter``) of every ``next`` and
    ``detect``, and ``clock()`` (CPU time, s) when each ``next`` was answered."""

    def __init__(self, *args: Any, clock: Callable[[], float] = time.process_time, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.clock = clock
        self.marks: list[tuple[int, float, float]] = []
        self.detect_marks: list[tuple[int, float, float]] = []
        self.cpu_marks: list[float] = []

    def detect(self, positions_m, time_s):  # noqa: ANN001, ANN201
        t0 = time.perf_counter()
        ids = super().detect(positions_m, time_s)
        self.detect_marks.append((self.seq, t0, time.perf_counter()))
        return ids

    def next(self, group: int, time_s: float):  # noqa: ANN201
        t0 = time.perf_counter()
        a = super().next(group, time_s)
        self.marks.append((self.seq, t0, time.perf_counter()))
        self.cpu_marks.append(self.clock())
        return a


def _play_robots(robots: list[tuple[MarkingClient, Any, str, float]], robot: Any, speed: float, go: Any,
                 results: Any) -> None:
    """Wait for the start, then play ``robots`` (client, scene, session id, delay) one after another; send each
    one's marks, makespan and picks."""
    go.wait()
    t0 = time.perf_counter()
    for c, sc, sid, delay_s in robots:
        time.sleep(max(0.0, t0 + delay_s - time.perf_counter()))
        t_start, cpu_start = time.perf_counter(), c.clock()
        run = play(c, robot, sc, speed=speed)
        c.close()
        c.close_channel()
        results.put((sid, {"next": c.marks, "detect": c.detect_marks, "start": t_start,
                           "start_cpu_s": c.cpu_marks[1] - cpu_start if len(c.cpu_marks) > 1 else 0.0,
                           "makespan_s": run.result.makespan_s, "picks": run.picks}))


def _robot_process(token: str, groups: list[Group], n: int, speed: float, planner: str, ready: Any, go: Any,
                   results: Any, finish: Any, cpus: tuple[int, ...] = (), stream: bool = False) -> None:
    """The robots of ``groups``: one group plays in this process's main thread, several each in a thread of its
    own (the ``threads`` generator). Warm up, connect every robot, wait for the start, play; then wait for every
    robot of the run to be done before exiting (an interpreter's exit is CPU the robots still at work would
    share). ``cpus``: the cores this process may run on (empty: any; see :func:`pin`); ``stream``: every robot's
    events on a ``Play`` stream."""
    from bench_service import scene_for

    if cpus:
        pin(os.getpid(), cpus)
    threaded = len(groups) > 1
    if threaded:
        sys.setswitchinterval(SWITCH_INTERVAL_S)
    clock = time.thread_time if threaded else time.process_time  # a robot's own CPU: its thread's, or its process's
    robot = paper_robot()
    play(LocalClient(OnlineSession(robot, "greedy")), robot, scene_for(robot, 5, 999))  # the robot's own kernels
    prepared = []
    for address, runs in groups:  # the robot's world and its connection exist before it starts
        prepared.append([])
        for sid, seed, delay_s in runs:
            c = MarkingClient(address, sid, token=token, retry_s=60, clock=clock, stream=stream)
            c.create(planner=planner, seed=seed)
            c.state()  # the channel is connected
            prepared[-1].append((c, scene_for(robot, n, seed), sid, delay_s))
    threads = [threading.Thread(target=_play_robots, args=(g, robot, speed, go, results), daemon=True)
               for g in prepared[1:]] if threaded else []
    for t in threads:
        t.start()  # each waits for the start itself
    ready.put(sum(len(r) for _, r in groups))
    _play_robots(prepared[0], robot, speed, go, results)
    for t in threads:
        t.join()
    finish.wait()


def pin(pid: int, cpus: tuple[int, ...]) -> None:
    """Let every thread of process ``pid`` run only on ``cpus`` (``sched_setaffinity``; threads made later inherit it).

    The load test's way to model robots that are other machines on a 2-core box: the server on one core, the
    robot processes on the other (``bench_service.py --server-cpus 0 --robot-cpus 1``), so the robots' own CPU
    in the start burst is not taken from the server's core. Other jobs on the machine still use both."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        os.sched_setaffinity(int(tid), set(cpus))


def process_cpu_s(pid: int) -> float:
    """CPU time (user + system, s) of process ``pid`` so far (``/proc``; Linux)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_robots(addresses: list[str], token: str, groups: list[list[tuple[str, int, float]]], n: int,
               speed: float, server_pids: list[int], planner: str = "greedy", cpus: tuple[int, ...] = (),
               generator: str = "threads", stream: bool = False) -> tuple[dict[str, dict], float, float]:
    """Every group of robots (each group's robots one after another) released together; the results of every
    robot (marks, makespan, picks), the run's wall time (s) and the servers' CPU time in its first
    :data:`BURST_S` (s). Group ``k`` plays against server ``k % len(addresses)``. ``generator``: ``"threads"``,
    every group a thread of one process; ``"processes"``, every group a process of its own (see the module
    docstring). ``cpus``: the cores of the robot processes (empty: any). ``stream``: the robots' events on ``Play``
    streams (``ServiceClient(stream=True)``), not a unary call each."""
    if generator not in GENERATORS:
        raise ValueError(f"unknown generator {generator!r}; use one of {', '.join(GENERATORS)}")
    addressed = [(addresses[k % len(addresses)], g) for k, g in enumerate(groups)]
    parts = [addressed] if generator == "threads" else [[a] for a in addressed]
    ctx = mp.get_context("spawn")
    ready, results, go, finish = ctx.Queue(), ctx.Queue(), ctx.Event(), ctx.Event()
    workers = [ctx.Process(target=_robot_process, args=(token, part, n, speed, planner, ready, go, results, finish,
                                                        cpus, stream), daemon=True) for part in parts]
    try:
        for p in workers:
            p.start()
        for _ in workers:
            ready.get(timeout=900)
        cpu0, t0 = sum(map(process_cpu_s, server_pids)), time.perf_counter()
        go.set()
        time.sleep(BURST_S)
        burst_cpu_s = sum(map(process_cpu_s, server_pids)) - cpu0
        marks = dict(results.get(timeout=3600) for g in groups for _ in g)
        wall_s = time.perf_counter() - t0
        finish.set()
        for p in workers:
            p.join()
    finally:  # an error or a signal (bench_service.py turns SIGTERM into SystemExit): no robot is left behind
        for p in workers:
            if p.is_alive():
                p.terminate()
                p.join()
    return marks, wall_s, burst_cpu_s
