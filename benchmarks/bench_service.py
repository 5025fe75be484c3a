"""Planning-service benchmarks: decision latency in process and over loopback, repair time, load.

Run:  python benchmarks/bench_service.py [--sizes 50 100 200] [--planners greedy ppo] [--load 20]

(a) decision latency p50/p99 of ``next`` at 50, 100, 200 fruits (dynamic scenes: retries
    p = 0.2, 20 % late detections), for each planner, in process (an ``OnlineSession`` called
    directly) and over loopback (``harvestplan serve`` in a child process, the robot here;
    the latency is the robot's wall time of the call: serialisation, the network stack, the
    decision and the journal commit). Two controls come with it: the server's own time of each
    Next, from its arrival in the handler to the journal commit (wall and CPU, from the live
    view's ``/api/sessions``; the worst session's p99), and a ``GetState`` (no work) timed right
    after every Next: the floor this machine puts under any call;
(b) repair after a failure, in process with greedy: the wall time of the failure ``report``
    plus the ``next`` of that group that follows it (the new assignment);
(c) load (benchmarks/service_load.py): ``--alone`` robots one at a time (17 at 50 fruits: over
    1000 decisions), then ``--load`` robots at once (started together, and with spread starts),
    back to back against one server, each paced at ``--speed`` times real time (started, warmed
    up and connected before the run, released together, alive until the run's end; ``--generator
    threads``, the default: the robots at once are threads of one process, ``processes``: each a
    process of its own, both: each round runs both, benchmarks/load_robots.py; ``--stream``: every
    robot's events on a ``Play`` stream): p50/p99 of a Next and the ratio, the Detect latency, the start
    to the first assignment, the CPU of the start burst, the load average, and each Next split
    into stages (request, queue, plan, journal, response) from the robot's and the server's
    marks. ``--server-autogroup -15`` puts the server in a scheduling group of its own (see
    :func:`own_autogroup`; run the benchmark itself at the same value, docs/benchmarks.md);
    ``--rounds R`` interleaves the single robots (in R blocks) with the runs at once, so baseline and
    burst share the machine's load; ``--same-scene`` gives every robot the same scene and seed
    (lock-step robots, the worst case); ``--servers K`` shards the sessions over K server processes
    (the client picks the server); ``--workers K`` starts one ``serve --workers K`` instead (robot k of a
    run at once has a session id pinned to worker k mod K, ``.w<k mod K>``, and is redirected there by
    worker 0; the single robots are on worker 0); ``--server aio`` runs every server of every part
    on grpc.aio (``serve --server aio``) instead of gRPC's thread pool;
(d) first: a fresh server (it warms greedy and ppo in the background from its start), then at
    once a ppo session: the time of its CreateSession and of its first Next.
Prints markdown tables and ratios (no assertions). Each server is warmed up first (numba
caches, the policy file; the benchmark waits for its warm-up to end) so the first call's
loading is not counted in (a)-(c). A server is given 180 s to stop after SIGTERM.
"""

from __future__ import annotations

import argparse
import json
import platform
import signal
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

import numpy as np

from harvestplan.online.robot import LocalClient, play, robot_scene
from harvestplan.online.session import OnlineSession
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import uniform_scene, with_retries

sys.path.insert(0, str(Path(__file__).parent))
from load_robots import GENERATORS, pin  # noqa: E402
from service_load import load_report  # noqa: E402

TOKEN = "bench"
_LIVE: list[subprocess.Popen] = []  # servers started and not yet stopped (stopped on any way out: see main)


def scene_for(robot, n: int, seed: int):  # noqa: ANN001, ANN201
    """A seeded dynamic scene: retries (p = 0.2), 20 % late detections within 2 s per fruit."""
    base = with_retries(uniform_scene(robot, n, np.random.default_rng(seed)), np.random.default_rng([seed, 1]), 0.2)
    return robot_scene(base, seed, late_fraction=0.2, late_horizon_s=2.0 * n)


def pct(xs: list[float]) -> tuple[float, float]:
    """p50 and p99 in milliseconds."""
    a = np.array(xs) * 1e3
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


class TimingClient(LocalClient):
    """A local client that also measures the CPU time of each ``next`` (this thread only), and the
    repair after a failure: the failure ``report`` plus the next ``next`` of its group (wall and CPU)."""

    def __init__(self, session: OnlineSession) -> None:
        super().__init__(session)
        self.cpu_s: list[float] = []
        self.pending: dict[int, tuple[float, float]] = {}
        self.repairs_s: list[float] = []
        self.repairs_cpu_s: list[float] = []

    def report(self, fruit_id: int, arm_id: int, outcome: str, start_s: float, end_s: float) -> None:
        t0, c0 = time.perf_counter(), time.thread_time()
        super().report(fruit_id, arm_id, outcome, start_s, end_s)
        if outcome == "failed":
            g = int(self.session.robot.arm_group[arm_id])
            self.pending[g] = (time.perf_counter() - t0, time.thread_time() - c0)

    def next(self, group: int, time_s: float):  # noqa: ANN201
        t0, c0 = time.perf_counter(), time.thread_time()
        a = super().next(group, time_s)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        self.cpu_s.append(cpu)
        if group in self.pending:
            w, c = self.pending.pop(group)
            self.repairs_s.append(w + wall)
            self.repairs_cpu_s.append(c + cpu)
        return a


def start_server(folder: Path, *extra: str, autogroup: int | None = None) -> tuple[subprocess.Popen, str, int]:
    """``harvestplan serve`` on a free loopback port in a child process; with ``autogroup``, in a session (and so
    a scheduling group) of its own at that nice value (see :func:`own_autogroup`; with ``--workers`` in ``extra``,
    every worker, each a session of its own). Returns worker 0's address and view port; the view ports of all
    workers are in ``folder / "ready.json"``."""
    ready = folder / "ready.json"
    ready.unlink(missing_ok=True)
    proc = subprocess.Popen([sys.executable, "-m", "harvestplan.cli.main", "serve", "--address", "127.0.0.1:0",
                             "--journal", str(folder / "bench.sqlite"), "--token", TOKEN, "--http-port", "0",
                             "--ready-file", str(ready), "--rate", "100000", *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=autogroup is not None)
    _LIVE.append(proc)  # from here on stopped on every way out, a failed start included (main's finally)
    if autogroup is not None:
        own_autogroup(proc.pid, autogroup)
    while not ready.exists():
        if proc.poll() is not None:
            raise RuntimeError("server failed to start")
        time.sleep(0.05)
    ports = json.loads(ready.read_text())
    for w in ports.get("workers", []):
        if autogroup is not None:
            own_autogroup(int(w["pid"]), autogroup)
        wait_warm(int(w["http_port"]))
    wait_warm(int(ports["http_port"]))
    return proc, f"127.0.0.1:{ports['grpc_port']}", int(ports["http_port"])


def own_autogroup(pid: int, nice: int) -> None:
    """Give process ``pid`` (the leader of a session of its own) the autogroup nice value ``nice``.

    With the kernel's autogroups (``/proc/sys/kernel/sched_autogroup_enabled``) CPU time is shared between
    sessions first, then between the threads of one; in one session the server's interpreter thread gets
    1/21 of the cores while 20 robot processes run, as if it were one more robot. Real robots are other
    machines, so the load test puts the server in a session of its own: the robots, however many, then
    share the cores with it as one group (both groups at the same value: an even split when both want
    more than a core). Setting a value below 0 needs root; refused, the server just keeps 0 (printed)."""
    try:
        Path(f"/proc/{pid}/autogroup").write_text(str(nice))
    except OSError as exc:
        print(f"(could not set the server's autogroup to {nice}: {exc}; it runs at its default)", flush=True)


def wait_warm(http_port: int, timeout_s: float = 600.0) -> None:
    """Until the server's start-up warm-up (and its garbage-collector freeze) is over: nothing timed runs
    beside it."""
    from urllib.request import urlopen

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with urlopen(f"http://127.0.0.1:{http_port}/api/server?token={TOKEN}", timeout=60) as r:  # noqa: S310
            if json.loads(r.read())["warm_done"]:
                return
        time.sleep(0.2)
    raise RuntimeError(f"the server's warm-up did not finish in {timeout_s:g} s")


def stop_server(proc: subprocess.Popen, timeout_s: float = 180.0) -> None:
    """SIGTERM, then wait: a server under load (or still loading PyTorch) can take tens of seconds to stop
    (its gRPC grace, the journal's last checkpoint, the interpreter's exit); killed only after ``timeout_s``."""
    if proc in _LIVE:
        _LIVE.remove(proc)
    if proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        print(f"(the server did not stop {timeout_s:g} s after SIGTERM; killed)", flush=True)
        proc.kill()
        proc.wait()


def server_view(http_port: int, prefix: str) -> list[dict]:
    """The live view's JSON of the sessions whose id starts with ``prefix``."""
    from urllib.request import urlopen

    with urlopen(f"http://127.0.0.1:{http_port}/api/sessions?token={TOKEN}", timeout=60) as r:  # noqa: S310 - loopback
        return [v for v in json.loads(r.read()) if v["session_id"].startswith(prefix)]


class ProbeClient:
    """A service client that also times a ``GetState`` (no work) right after every ``next``."""

    def __init__(self, client) -> None:  # noqa: ANN001
        self.client, self.probe_s = client, []

    def detect(self, positions_m, time_s):  # noqa: ANN001, ANN201
        return self.client.detect(positions_m, time_s)

    def report(self, *args) -> None:  # noqa: ANN002
        self.client.report(*args)

    def next(self, group: int, time_s: float):  # noqa: ANN201
        a = self.client.next(group, time_s)
        t0 = time.perf_counter()
        self.client.state()
        self.probe_s.append(time.perf_counter() - t0)
        return a


def remote_run(address: str, sid: str, planner: str, robot, scene, seed: int, speed: float = 0.0,  # noqa: ANN001, ANN201
               probe: list[float] | None = None, stream: bool = False):
    """One robot over loopback; returns its PlayResult (``probe`` gets the GetState times, if given; ``stream``:
    the events on a Play stream)."""
    from harvestplan.service.client import ServiceClient

    c = ServiceClient(address, sid, token=TOKEN, retry_s=60, stream=stream)
    c.create(planner=planner, seed=seed)
    pc = ProbeClient(c) if probe is not None else c
    run = play(pc, robot, scene, speed=speed)
    if probe is not None:
        probe += pc.probe_s
    c.close()
    c.close_channel()
    return run


def latency_table(robot, sizes: list[int], planners: list[str], address: str, http_port: int,  # noqa: ANN001
                  runs: int) -> list[str]:
    """Rows: planner, fruits, in-process p50/p99, loopback p50/p99 and its controls (ms), decisions."""
    rows = ["| planner | fruits | in process p50 / p99 (ms) | in process CPU p50 / p99 (ms) | "
            "loopback p50 / p99 (ms) | server wall p50 / p99 (ms) | server CPU p50 / p99 (ms) | "
            "GetState p50 / p99 (ms) | decisions |", "|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(rows), flush=True)
    warm = scene_for(robot, 15, 999)
    for planner in planners:  # every planner warm before any is timed: the server warms them in the
        play(LocalClient(OnlineSession(robot, planner, seed=0)), robot, warm)  # background, and a warm-up
        remote_run(address, f"warm-{planner}", planner, robot, warm, 0)  # still running would be timed too
    for planner in planners:
        for n in sizes:
            timer = TimingClient(OnlineSession(robot, planner))
            local_s, remote_s, probe_s, same = [], [], [], True
            for r in range(runs):  # several seeded scenes per size, so p99 is not just the maximum
                sc = scene_for(robot, n, 10 * n + r)
                timer.session = OnlineSession(robot, planner, seed=r, max_fruits=n)
                local = play(timer, robot, sc)
                remote = remote_run(address, f"lat-{planner}-{n}-{r}", planner, robot, sc, r, probe=probe_s)
                local_s += local.latencies_s
                remote_s += remote.latencies_s
                same &= remote.picks == local.picks
            (l50, l99), (r50, r99), (c50, c99) = pct(local_s), pct(remote_s), pct(timer.cpu_s)
            (g50, g99), views = pct(probe_s), server_view(http_port, f"lat-{planner}-{n}-")
            w50, w99 = np.median([v["next_handler_ms_p50"] for v in views]), max(v["next_handler_ms_p99"] for v in views)
            s50 = np.median([v["next_handler_cpu_ms_p50"] for v in views])
            s99 = max(v["next_handler_cpu_ms_p99"] for v in views)
            rows.append(f"| {planner} | {n} | {l50:.2f} / {l99:.2f} | {c50:.2f} / {c99:.2f} | {r50:.2f} / {r99:.2f} | "
                        f"{w50:.2f} / {w99:.2f} | {s50:.2f} / {s99:.2f} | {g50:.2f} / {g99:.2f} | "
                        f"{len(local_s)}{'' if same else ' (runs differ!)'} |")
            print(rows[-1], flush=True)
    return rows


def repair_table(robot, sizes: list[int]) -> list[str]:  # noqa: ANN001
    """Rows: fruits, failures, repair p50/p99/max (ms), in process with greedy."""
    rows = ["| fruits | failures repaired | repair p50 / p99 (ms) | repair CPU p50 / p99 (ms) |", "|---|---|---|---|"]
    print("\n".join(rows), flush=True)
    play(LocalClient(OnlineSession(robot, "greedy")), robot, scene_for(robot, 15, 999))
    for n in sizes:
        timer = TimingClient(OnlineSession(robot, "greedy", seed=0, max_fruits=n))
        for seed in range(3):  # three scenes per size: enough failures for a p99
            timer.session = OnlineSession(robot, "greedy", seed=0, max_fruits=n)
            play(timer, robot, scene_for(robot, n, n + seed))
        (p50, p99), (c50, c99) = pct(timer.repairs_s), pct(timer.repairs_cpu_s)
        rows.append(f"| {n} | {len(timer.repairs_s)} | {p50:.3f} / {p99:.3f} | {c50:.3f} / {c99:.3f} |")
        print(rows[-1], flush=True)
    return rows


def _exit_on_signal(signum: int, frame: object) -> None:
    """SIGTERM or SIGHUP: leave through the ``finally`` blocks (Python's default would end the process at once and
    leave its servers running: each is a session of its own, which the signal to this one does not reach)."""
    raise SystemExit(128 + signum)


def stop_all() -> None:
    """Stop every server still running (the benchmark's way out, however it ends); signals are ignored meanwhile
    (a second Ctrl-C or SIGTERM does not cut the stopping short) and handled as before afterwards."""
    before = {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    try:
        while _LIVE:
            stop_server(_LIVE[-1])
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def first_session(robot, folder: Path, n: int, server: str = "sync") -> list[str]:  # noqa: ANN001
    """A fresh server (``serve --server server``), then at once a ppo session: its CreateSession and first Next (ms),
    and the rest."""
    from harvestplan.service.client import ServiceClient

    folder.mkdir(exist_ok=True)
    t_start = time.perf_counter()
    proc, address, _ = start_server(folder, "--server", server)
    try:
        t_ready = time.perf_counter()
        c = ServiceClient(address, "first-ppo", token=TOKEN, retry_s=120, call_timeout_s=120)
        c.create(planner="ppo", seed=0)
        t_created = time.perf_counter()
        run = play(c, robot, scene_for(robot, n, 77))
        c.close_channel()
    finally:
        stop_server(proc)
    first, rest = run.latencies_s[0] * 1e3, pct(run.latencies_s[1:])
    return ["| server start to ready (s) | CreateSession (s) | first Next (ms) | later Next p50 / p99 (ms) |",
            "|---|---|---|---|",
            f"| {t_ready - t_start:.2f} | {t_created - t_ready:.2f} | {first:.2f} | {rest[0]:.2f} / {rest[1]:.2f} |"]


def start_workers(folder: Path, args: argparse.Namespace) -> tuple[subprocess.Popen, str, list[int]]:
    """One ``serve --workers K`` (worker k pinned to ``--server-cpus[k mod len]`` when given): the process, worker
    0's address and every worker's view port."""
    proc, address, _ = start_server(folder, "--server", args.server, "--workers", str(args.workers), "--concurrent-events",
                                    str(args.concurrent_events), "--detect-slack-ms", str(args.detect_slack_ms),
                                    "--threads", str(args.threads), autogroup=args.server_autogroup)
    workers = json.loads((folder / "ready.json").read_text())["workers"]
    if args.server_cpus:
        for k, w in enumerate(workers):
            pin(int(w["pid"]), (args.server_cpus[k % len(args.server_cpus)],))
    return proc, address, [int(w["http_port"]) for w in workers]


def start_servers(folder: Path, args: argparse.Namespace) -> list[tuple[subprocess.Popen, str, int]]:
    """``args.servers`` servers (each with a journal of its own, in a subfolder), pinned as ``--server-cpus`` says:
    one server gets all those cores, several get one each in turn."""
    out = []
    for k in range(args.servers):
        sub = folder / f"server{k}"
        sub.mkdir()
        out.append(start_server(sub, "--server", args.server, "--concurrent-events", str(args.concurrent_events),
                                "--detect-slack-ms",
                                str(args.detect_slack_ms), "--threads", str(args.threads), autogroup=args.server_autogroup))
        if args.server_cpus:
            cpus = args.server_cpus if args.servers == 1 else [args.server_cpus[k % len(args.server_cpus)]]
            pin(out[-1][0].pid, tuple(cpus))
    return out


def main() -> None:
    """Run (a)-(c) and print markdown."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--planners", nargs="+", default=["greedy", "ppo"])
    ap.add_argument("--parts", nargs="+", default=["latency", "repair", "load", "first"],
                    choices=["latency", "repair", "load", "first"])
    ap.add_argument("--runs", type=int, default=3, help="seeded scenes per size")
    ap.add_argument("--load", type=int, default=20, help="concurrent robots (0: skip)")
    ap.add_argument("--load-fruits", type=int, default=50)
    ap.add_argument("--load-planner", default="greedy", help="the planner of the load test's sessions")
    ap.add_argument("--alone", type=int, default=17,
                    help="robots run one at a time for the baseline (17 at 50 fruits: over 1000 decisions)")
    ap.add_argument("--speed", type=float, default=20.0, help="pace of the load test (x real time)")
    ap.add_argument("--starts", nargs="+", default=["together", "staggered"], choices=["together", "staggered"],
                    help="load runs: robots released at the same instant, and/or spread over one decision interval")
    ap.add_argument("--rounds", type=int, default=1,
                    help="interleave the load runs: the single robots in this many blocks, each followed by one run of "
                         "every --starts (service_load.plan_runs): baseline and burst under the same load")
    ap.add_argument("--servers", type=int, default=1,
                    help="servers (processes) the load runs' sessions are sharded over by the client, robot k on server "
                         "k mod this: what a multi-process server would give (the single robots use the first)")
    ap.add_argument("--workers", type=int, default=1,
                    help="start one server with serve --workers K (instead of --servers): robot k of a run at once is "
                         "pinned to worker k mod K by its session id and redirected there by worker 0")
    ap.add_argument("--same-scene", action="store_true",
                    help="every load robot plays the same scene and seed: lock-step robots, the worst case")
    ap.add_argument("--concurrent-events", type=int, default=1, help="the server's --concurrent-events (0: no bound)")
    ap.add_argument("--server-autogroup", type=int, default=None,
                    help="run the server in a session of its own at this autogroup nice value (see own_autogroup; "
                         "set it to the benchmark's own, e.g. -15 when the benchmark runs at -15)")
    ap.add_argument("--server-cpus", type=int, nargs="+", default=[],
                    help="pin the server's threads to these cores (default: any); with --robot-cpus, a model of robots "
                         "that are other machines on a small box (service_load.pin)")
    ap.add_argument("--generator", nargs="+", default=["threads"], choices=list(GENERATORS),
                    help="how the robots at once run: threads of one process, or a process each; both: every round "
                         "runs every start with each, against the same single baseline (benchmarks/load_robots.py)")
    ap.add_argument("--stream", action="store_true",
                    help="the load test's robots (the single ones too) send their events on a Play stream, not a call each")
    ap.add_argument("--robot-cpus", type=int, nargs="+", default=[], help="pin the load test's robot processes to these cores")
    ap.add_argument("--threads", type=int, default=0, help="the server's --threads (0: its default)")
    ap.add_argument("--server", default="sync", choices=["sync", "aio"],
                    help="the server's --server: gRPC's thread-pool server or grpc.aio's event loop (every part)")
    ap.add_argument("--detect-slack-ms", type=float, default=200.0,
                    help="the server's --detect-slack-ms (0: events first come first served)")
    args = ap.parse_args()
    robot = paper_robot()
    print(f"{date.today()} on {platform.node()} ({platform.processor() or platform.machine()}), "
          f"python {platform.python_version()}\n")
    if args.workers > 1 and args.servers > 1:
        ap.error("give --servers (client-side shards) or --workers (one multi-process server), not both")
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _exit_on_signal)
    try:
        run(args, robot)
    finally:
        stop_all()


def run(args: argparse.Namespace, robot) -> None:  # noqa: ANN001
    """The parts ``args`` asks for, against servers started here (all stopped before their folder goes)."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            if args.workers > 1:
                _, address, load_views = start_workers(Path(tmp), args)
                http_port, load_addresses = load_views[0], [address]
            else:
                servers = start_servers(Path(tmp), args)
                _, address, http_port = servers[0]
                load_addresses, load_views = [s[1] for s in servers], [s[2] for s in servers]
            print(f"server: {args.server}; server cores: {args.server_cpus or 'any'}; robot cores: {args.robot_cpus or 'any'}\n", flush=True)
            if "latency" in args.parts:
                latency_table(robot, args.sizes, args.planners, address, http_port, args.runs)
                print()
            if "repair" in args.parts:
                repair_table(robot, args.sizes)
            if args.load and "load" in args.parts:
                warm_ids = [f"warm-load.w{k}" for k in range(args.workers)] if args.workers > 1 else ["warm-load"]
                for addr in load_addresses:
                    for sid in warm_ids:
                        remote_run(addr, sid, args.load_planner, robot, scene_for(robot, 15, 999), 0, stream=args.stream)
                print("\n" + "\n".join(load_report(load_addresses, load_views, TOKEN, args.load, args.load_fruits,
                                                   args.speed, args.alone, args.starts, args.load_planner,
                                                   tuple(args.robot_cpus), args.rounds, args.same_scene,
                                                   args.workers, tuple(args.generator), args.stream)), flush=True)
        finally:
            stop_all()
        if "first" in args.parts:
            print("\n" + "\n".join(first_session(robot, Path(tmp) / "first", 50, args.server)))


if __name__ == "__main__":
    main()
