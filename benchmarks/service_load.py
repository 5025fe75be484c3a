"""The planning service under load: N robots at once against one server, and where a Next's time goes.

Used by ``bench_service.py --parts load`` (see its docstring). One script run measures, back to
back on one server and under the same machine conditions:

1. **single**: ``alone`` robots one after another, in one process of their own (one session
   open at a time): the baseline;
2. **together**: ``robots`` robots at once (one session each), released in the same instant:
   every robot sends its first Detect and a Next per group at once, a burst;
3. **staggered**: the same robots, each starting after a seeded delay drawn uniformly from one
   decision interval (``DECISION_S`` of real time, over the pace): independent robots.

With ``rounds`` > 1 the single robots are cut into blocks, each followed by one run of every start
(:func:`plan_runs`): the baseline and the runs at once then sample the same load.

Every robot is a full robot-sim session (its scene, seed, simulator, detections and reports),
started, warmed up and connected before the run and released together; each paces itself at
``speed`` x real time. ``generators`` says how the robots of 2 and 3 run
(``benchmarks/load_robots.py``): ``threads``, every robot a thread of one process (real robots are
other machines: the emulation takes at most one interpreter's CPU from the server's cores), or
``processes``, every robot a process of its own (20 interpreters, sessions 3-8's generator). With
both, every round runs every start with each generator, against the same baseline (the single
robots: one process, one robot at a time, the same for both). After the runs, every robot's
makespan and picks are compared with the in-process run of its scene and seed. The load average
(1 min) is printed before and after each run: on a shared machine, read the wall-clock figures
next to it.

For every ``Next`` the robot notes when it sent the call and when the answer came back, and the
server notes (``/api/timings``, see :data:`harvestplan.service.server.MARKS`) when its handler was
entered, had the session's lock, had the decision and had the journal commit. ``time.perf_counter``
is the system-wide monotonic clock on Linux, so the marks of both sides line up, and each Next
splits into stages:

* ``request``: robot sends -> server handler entered (client serialisation, loopback, gRPC's
  server poll thread and thread pool, deserialisation);
* ``queue``: waiting for the session's lock and for an event slot (``serve --concurrent-events``);
* ``plan``: the decision (``OnlineSession.next``);
* ``journal``: the SQLite commit (the journal's writer lock included);
* ``response``: commit -> the robot has the answer (serialisation, loopback, the robot's thread).
"""

from __future__ import annotations

import json
import os
from urllib.request import urlopen

import numpy as np
from load_robots import BURST_S, run_robots

from harvestplan.online.robot import LocalClient, play
from harvestplan.online.session import OnlineSession
from harvestplan.robot.io import paper_robot

STAGES = ("request", "queue", "plan", "journal", "response")
DECISION_S = 4.0  # a real robot asks for about one decision per group every 4 s (a pick takes 5-8 s, Table 4)


def server_marks(http_port: int, token: str) -> dict[str, list]:
    """The server's Next marks per session (``/api/timings``)."""
    with urlopen(f"http://127.0.0.1:{http_port}/api/timings?token={token}", timeout=60) as r:  # noqa: S310 - loopback
        return {sid: v["marks"] for sid, v in json.loads(r.read()).items()}


def split(client: dict[str, list], server: dict[str, list]) -> dict[str, np.ndarray]:
    """Per Next (joined on session and seq): total, each stage and the server's CPU, in ms."""
    rows = []
    for sid, robot in client.items():
        srv = {int(m[0]): m for m in server.get(sid, [])}
        for seq, sent, got in robot["next"]:
            m = srv.get(int(seq))
            if m is None:
                continue
            _, enter, locked, planned, done, cpu = m
            rows.append((got - sent, enter - sent, locked - enter, planned - locked, done - planned, got - done,
                         cpu, sent))
    a = np.array(rows).reshape(-1, 8)
    t_first = a[:, 7].min() if a.size else 0.0
    out = {"total": a[:, 0] * 1e3, **{s: a[:, 1 + k] * 1e3 for k, s in enumerate(STAGES)}, "cpu": a[:, 6] * 1e3}
    out["at_s"] = a[:, 7] - t_first
    return out


def stage_rows(label: str, s: dict[str, np.ndarray]) -> list[str]:
    """Markdown rows: p50, p99, and the mean over the slowest 1 % of Nexts, of every stage."""
    slow = s["total"] >= np.percentile(s["total"], 99)
    cells = {k: s[k] for k in ("total", *STAGES, "cpu")}
    return [f"| {label} | {what} | " + " | ".join(f"{f(v):.2f}" for v in cells.values()) + " |"
            for what, f in (("p50", lambda v: np.percentile(v, 50)), ("p99", lambda v: np.percentile(v, 99)),
                            ("slowest 1 %, mean", lambda v: v[slow].mean()))]


def _stats(label: str, s: dict[str, np.ndarray], robots: dict[str, dict], base_p99: float) -> str:
    p50, p99 = np.percentile(s["total"], [50, 99])
    detect_ms = np.array([got - sent for r in robots.values() for _, sent, got in r["detect"]]) * 1e3
    first_ms = np.array([r["next"][0][2] - r["start"] for r in robots.values() if r["next"]]) * 1e3
    return (f"| {label} | {len(robots)} | {s['total'].size} | {p50:.2f} | {p99:.2f} | {p99 / base_p99:.2f} | "
            f"{np.percentile(s['cpu'], 50):.2f} / {np.percentile(s['cpu'], 99):.2f} | "
            f"{np.percentile(detect_ms, 50):.2f} / {np.percentile(detect_ms, 99):.2f} | "
            f"{np.percentile(first_ms, 50):.1f} / {first_ms.max():.1f} |")


def server_pid(http_port: int, token: str) -> int:
    """The server's process id (``/api/server``)."""
    with urlopen(f"http://127.0.0.1:{http_port}/api/server?token={token}", timeout=60) as r:  # noqa: S310 - loopback
        return int(json.loads(r.read())["pid"])


def burst_line(name: str, robots: dict[str, dict], burst_cpu_s: list[float]) -> str:
    """The CPU the start of a run costs: the server's in its first BURST_S, the robots' up to their second answer
    (with several rounds: the server's per run, the robots' the sum over the runs)."""
    cpu_ms = np.array([r["start_cpu_s"] for r in robots.values()]) * 1e3
    server = ", ".join(f"{x * 1e3:.0f}" for x in burst_cpu_s)
    return (f"{name}: server CPU in the run's first {BURST_S:g} s {server} ms; the robots' own CPU from "
            f"their start to their second assignment {cpu_ms.sum():.0f} ms in all ({np.median(cpu_ms):.1f} ms each, median)")


def run_name(start: str, generator: str, generators: list[str]) -> str:
    """A run's name (and its session ids' prefix): the start, with the generator when several are compared."""
    return start if len(generators) == 1 else f"{start}-{generator}"


def plan_runs(robots: int, alone: int, starts: list[str], speed: float, rounds: int = 1, same_scene: bool = False,
              workers: int = 1, generators: tuple[str, ...] = ("threads",)
              ) -> list[tuple[str, str, list[list[tuple[str, int, float]]]]]:
    """The runs of a load report, in order: ``(name, generator, groups of (session id, seed, start delay))``.

    ``rounds`` > 1 interleaves them: the single robots are cut into ``rounds`` blocks and each block is followed
    by one run of every start (with every generator, in turn), so the baseline and the runs at once sample the
    same stretch of a shared machine's load (a baseline taken while the machine was quiet and a burst taken while
    it was not, or the other way round, made the ratio a matter of luck: docs/benchmarks.md, session 6).
    ``same_scene``: every robot plays the same scene and seed (seed 500), so 20 robots stay in lock-step for the
    whole run (every robot asks at the same instant at every step: the worst case); otherwise robot ``i`` plays
    seed ``500 + i``. ``workers`` > 1 (``serve --workers``): robot ``i`` of a run at once gets the session id
    suffix ``.w<i mod workers>`` (pinned to that worker), a single robot ``.w0``."""
    tag = (lambda i: f".w{i % workers}") if workers > 1 else (lambda i: "")
    spread_s = DECISION_S / speed
    rng = np.random.default_rng(7)
    seed = (lambda i: 500) if same_scene else (lambda i: 500 + i)
    blocks = np.array_split(np.arange(alone), rounds)
    gens = list(generators)
    runs: list[tuple[str, str, list[list[tuple[str, int, float]]]]] = []
    for r, block in enumerate(blocks):
        runs.append(("single", gens[0], [[(f"alone-{i}{tag(0)}", seed(int(i)), 0.0) for i in block]]))
        for start in starts:
            delays = rng.uniform(0.0, spread_s, robots) if start == "staggered" else np.zeros(robots)
            for gen in gens:
                name = run_name(start, gen, gens)
                runs.append((name, gen, [[(f"{name}-r{r}-{i}{tag(i)}", seed(i), float(delays[i]))]
                                         for i in range(robots)]))
    return runs


def agreement_line(robots: dict[str, dict], seeds: dict[str, int], n: int, planner: str) -> str:
    """How many robots' makespan and picks equal the in-process run of their scene and seed (the same session
    planner and seed, :class:`LocalClient`, no pacing)."""
    from bench_service import scene_for

    robot = paper_robot()
    local: dict[int, tuple[float, list]] = {}
    same = []
    for sid, r in robots.items():
        seed = seeds[sid]
        if seed not in local:
            run = play(LocalClient(OnlineSession(robot, planner, seed=seed)), robot, scene_for(robot, n, seed))
            local[seed] = (run.result.makespan_s, run.picks)
        same.append(r["makespan_s"] == local[seed][0] and [tuple(p) for p in r["picks"]] == local[seed][1])
    differ = sorted(sid for sid, ok in zip(robots, same) if not ok)
    return (f"Service and in process agree (makespan and picks, {len(local)} scenes): {sum(same)} of {len(same)} "
            "robots" + (f"; differ: {', '.join(differ)}" if differ else ""))


def _labels(robots: int, alone: int, spread_s: float, names: list[str]) -> dict[str, str]:
    """The table's label of every run name."""
    base = {"single": f"1 robot at a time (x{alone})", "together": f"{robots} at once, started together",
            "staggered": f"{robots} at once, starts spread over {spread_s:.2f} s"}
    out = {}
    for name in names:
        start, _, gen = name.partition("-")
        out[name] = base[start] + (f", {gen}" if gen else "")
    return out


def load_report(addresses: list[str], http_ports: list[int], token: str, robots: int, n: int, speed: float, alone: int,
                starts: list[str], planner: str = "greedy", robot_cpus: tuple[int, ...] = (), rounds: int = 1,
                same_scene: bool = False, workers: int = 1, generators: tuple[str, ...] = ("threads",),
                stream: bool = False) -> list[str]:
    """Run single, then each start of the load (see the module docstring and :func:`plan_runs`); markdown tables
    and the load average. ``robot_cpus``: the cores every robot process (the single baseline's too) may run on
    (empty: any). Several ``addresses`` (and their live views' ``http_ports``): robot ``k`` of a run at once
    plays against server ``k % len(addresses)``, the single robots against the first. ``workers`` > 1: one
    ``serve --workers`` at ``addresses[0]``, ``http_ports`` its workers' views (see :func:`plan_runs`).
    ``generators``: how the robots at once run (``benchmarks/load_robots.py``); ``stream``: every robot (the single
    ones too) sends its events on a ``Play`` stream."""
    spread_s = DECISION_S / speed
    runs = plan_runs(robots, alone, starts, speed, rounds, same_scene, workers, generators)
    marks: dict[str, dict] = {}
    walls: dict[str, list[float]] = {}
    bursts: dict[str, list[float]] = {}
    loads, pids = [os.getloadavg()[0]], [server_pid(port, token) for port in http_ports]
    srv: dict[str, list] = {}
    for name, gen, groups in runs:
        m, wall_s, burst_s = run_robots(addresses, token, groups, n, speed, pids, planner, robot_cpus, gen,
                                         stream)
        for port in http_ports:  # after each run: a server lets the oldest closed sessions go beyond its max_sessions
            srv.update(server_marks(port, token))
        marks.setdefault(name, {}).update(m)
        walls.setdefault(name, []).append(wall_s)
        bursts.setdefault(name, []).append(burst_s)
        loads.append(os.getloadavg()[0])
    seeds = {sid: seed for _, _, groups in runs for g in groups for sid, seed, _ in g}
    splits = {name: split(m, srv) for name, m in marks.items()}
    base = float(np.percentile(splits["single"]["total"], 99))
    labels = _labels(robots, alone, spread_s, list(marks))
    lines = ["load average (1 min, " + f"{os.cpu_count()} cores) before and after each run: "
             + ", ".join(f"{x:.2f}" for x in loads) + f" (runs: {', '.join(name for name, _, _ in runs)})", "",
             f"{planner}, {n} fruits per robot, {speed:g}x real time, robots at once: {' and '.join(generators)}, "
             + ("events on Play streams, " if stream else "a unary call per event, ")
             + ("every robot the same scene and seed (lock-step)" if same_scene else "robot i: seed 500 + i")
             + (f", {rounds} interleaved rounds" if rounds > 1 else "")
             + (f", sessions sharded over {len(addresses)} servers" if len(addresses) > 1 else "")
             + (f", one server of {workers} workers (robot k on worker k mod {workers})" if workers > 1 else "")
             + (f", robots pinned to cores {list(robot_cpus)}" if robot_cpus else ", robots on any core") + ":", "",
             "| run | robots finished | Nexts | Next p50 (ms) | Next p99 (ms) | p99 / single | server CPU p50 / p99 (ms) "
             "| Detect p50 / p99 (ms) | start to first assignment p50 / max (ms) |",
             "|---|---|---|---|---|---|---|---|---|"]
    lines += [_stats(labels[k], v, marks[k], base) for k, v in splits.items()]
    if rounds > 1:
        lines += ["", "Per round (Next p99, ms): " + "; ".join(
            f"round {r + 1}: " + ", ".join(f"{k} {round_p99(marks[k], srv, k, r, rounds):.2f}" for k in marks)
            for r in range(rounds))]
    lines += ["", "Wall time of each run (s): " + ", ".join(f"{k} " + " + ".join(f"{x:.1f}" for x in w)
                                                          for k, w in walls.items()), ""]
    lines += [burst_line(k, marks[k], bursts[k]) for k in marks] + [""]
    all_robots = {sid: r for m in marks.values() for sid, r in m.items()}
    lines += [agreement_line(all_robots, seeds, n, planner), ""]
    return lines + stage_lines(splits)


def round_p99(robots: dict[str, dict], srv: dict[str, list], name: str, r: int, rounds: int) -> float:
    """The Next p99 (ms) of round ``r`` of run ``name`` (session ids of :func:`plan_runs`)."""
    if name == "single":
        block = set(np.array_split(np.arange(len(robots)), rounds)[r].tolist())
        ids = [sid for sid in robots if int(sid.split("-")[1].split(".")[0]) in block]
    else:
        ids = [sid for sid in robots if sid.startswith(f"{name}-r{r}-")]
    return float(np.percentile(split({sid: robots[sid] for sid in ids}, srv)["total"], 99))


def stage_lines(splits: dict[str, dict[str, np.ndarray]]) -> list[str]:
    """The stage split of every run, and when its slowest 1 % of Nexts were sent."""
    lines = ["Where a Next's time goes (ms; the stages in benchmarks/service_load.py's docstring):", "",
             "| run | statistic | total | " + " | ".join(STAGES) + " | server CPU |", "|---|---|" + "---|" * 7]
    for k, v in splits.items():
        lines += stage_rows(k, v)
    for k, v in splits.items():
        slow = v["total"] >= np.percentile(v["total"], 99)
        lines.append(f"\n{k}: the slowest 1 % of Nexts were sent at {np.round(np.sort(v['at_s'][slow]), 2).tolist()} "
                     "s after the run's first")
    return lines
