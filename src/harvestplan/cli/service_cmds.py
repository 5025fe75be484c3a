"""``harvestplan serve`` (the planning service) and ``harvestplan robot-sim`` (a robot that plays against it)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import numpy as np
import typer

from harvestplan.cli.common import console, emit_json, get_robot, get_scene, out_console
from harvestplan.errors import HarvestPlanError
from harvestplan.service import DEFAULT_SERVER, SERVERS
from harvestplan.util.files import atomic_write_text

if TYPE_CHECKING:
    from harvestplan.service.client import ServiceClient


def _need_grpc() -> None:
    try:
        import google.protobuf  # noqa: F401
        import grpc  # noqa: F401
    except ImportError:
        raise HarvestPlanError('the service needs grpcio and protobuf: pip install "harvestplan[service]"') from None


def _read_bytes(path: Path, what: str) -> bytes:
    if not path.is_file():
        raise HarvestPlanError(f"{what} file {path} not found")
    return path.read_bytes()


def _read(path: Path | None, what: str) -> bytes | None:
    return None if path is None else _read_bytes(path, what)


def _warm_names(warm: str | None) -> tuple[str, ...]:
    from harvestplan.planners.registry import available_planners

    if warm is None:  # ppo only where its extra (PyTorch) is installed
        return tuple(w for w in ("greedy", "ppo") if w in available_planners())
    names = tuple(w.strip() for w in warm.split(",") if w.strip() and w.strip() != "none")
    unknown = [w for w in names if w not in available_planners()]
    if unknown:
        raise HarvestPlanError(f"--warm: unknown planner {unknown[0]!r}; choose from {', '.join(available_planners())} "
                               "or 'none'")
    return names


def serve(
    address: Annotated[str, typer.Option(help="gRPC host:port (port 0: any free one); with --workers K, worker k "
                                              "listens on port + k.")] = "127.0.0.1:50051",
    journal: Annotated[Path, typer.Option(help="SQLite journal; open sessions in it are resumed (with --workers K: "
                                               "one per worker, NAME.wK.sqlite).")] = Path("sessions.sqlite"),
    token: Annotated[str | None, typer.Option(help="Bearer token clients must send (default: $HARVESTPLAN_TOKEN).")] = None,
    tls_cert: Annotated[Path | None, typer.Option(help="TLS certificate chain (PEM); with --tls-key.")] = None,
    tls_key: Annotated[Path | None, typer.Option(help="TLS private key (PEM).")] = None,
    http_port: Annotated[int, typer.Option(help="Port of the live web view on the gRPC host (0: any free, -1: off); "
                                                "with --workers K, worker 0's (it shows every worker's sessions).")] = 8080,
    workers: Annotated[int, typer.Option(help="Server processes; sessions are spread over them by id and a client "
                                              "is redirected to its session's worker (docs/online.md).")] = 1,
    max_sessions: Annotated[int, typer.Option(help="Open sessions at most (per worker).")] = 64,
    max_fruits: Annotated[int, typer.Option(help="Fruits per session at most.")] = 1000,
    max_events: Annotated[int, typer.Option(help="Events per session at most.")] = 200_000,
    rate: Annotated[float, typer.Option(help="Events per second per session (sustained).")] = 2000.0,
    concurrent_events: Annotated[int, typer.Option(help="Events of all sessions applied at once; the others queue, "
                                                        "decisions first (0: no bound).")] = 1,
    detect_slack_ms: Annotated[float, typer.Option(help="How long a queued Detect may wait behind decisions (Next, "
                                                       "Report) that came after it (0: first come first served).")] = 200.0,
    threads: Annotated[int, typer.Option(help="gRPC threads serving calls (0: one per session allowed, plus 4).")] = 0,
    ready_file: Annotated[Path | None, typer.Option(help="Write {grpc_port, http_port} JSON here once serving.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the bound ports as one JSON record once serving.")] = False,
    warm: Annotated[str | None, typer.Option(help="Planners to warm up in the background from the start (comma-separated, "
                                                  "or 'none'; default greedy and ppo): kernels and policy load before any "
                                                  "decision.")] = None,
    advertise_host: Annotated[str | None, typer.Option(help="With --workers: the host clients reach the workers by, "
                                                            "named in redirects (default: the --address host; needed "
                                                            "for 0.0.0.0).")] = None,
    server: Annotated[str, typer.Option(help="gRPC server: sync (a thread per call in flight) or aio (grpc.aio: calls "
                                             "as coroutines of one event loop; docs/online.md).")] = DEFAULT_SERVER,
    worker_of: Annotated[str | None, typer.Option(hidden=True, help="Internal (--workers): 'k;grpc addresses;views'.")] = None,
) -> None:
    """Serve online planning sessions over gRPC, with a live web view, until interrupted."""
    _need_grpc()
    from harvestplan.cli.serve_workers import ServeOptions, serve_one, supervise

    token = token or os.environ.get("HARVESTPLAN_TOKEN") or None
    if (tls_cert is None) != (tls_key is None):
        raise HarvestPlanError("TLS needs both --tls-cert and --tls-key")
    for name, value in (("--concurrent-events", concurrent_events), ("--threads", threads)):
        if value < 0:
            raise HarvestPlanError(f"{name} must be 0 (no bound / the default) or more, not {value}")
    if detect_slack_ms < 0:
        raise HarvestPlanError(f"--detect-slack-ms must be 0 or more, not {detect_slack_ms:g}")
    if workers < 1:
        raise HarvestPlanError(f"--workers must be 1 or more, not {workers}")
    if server not in SERVERS:
        raise HarvestPlanError(f"--server must be one of {', '.join(SERVERS)}, not {server!r}")
    opts = ServeOptions(address=address, journal=journal, token=token, tls_cert=tls_cert, tls_key=tls_key,
                        http_port=http_port, max_sessions=max_sessions, max_fruits=max_fruits, max_events=max_events,
                        rate=rate, concurrent_events=concurrent_events, detect_slack_ms=detect_slack_ms,
                        threads=threads, warm=_warm_names(warm), ready_file=ready_file, json_out=json_out,
                        advertise_host=advertise_host, server=server)
    if workers > 1 and worker_of is None:
        supervise(opts, workers)
    else:
        serve_one(opts, worker_of)


def robot_sim(
    server: Annotated[str | None, typer.Option(help="host:port of `harvestplan serve` (omit with --in-process).")] = None,
    in_process: Annotated[bool, typer.Option(help="Play against a session in this process (no service).")] = False,
    session_id: Annotated[str | None, typer.Option(help="Session id (default: robot-sim-<planner>-<seed>).")] = None,
    token: Annotated[str | None, typer.Option(help="Bearer token (default: $HARVESTPLAN_TOKEN).")] = None,
    tls_ca: Annotated[Path | None, typer.Option(help="CA certificate (PEM) to trust for TLS.")] = None,
    robot: Annotated[str, typer.Option(help="Robot: built-in name (the service takes built-in names only).")] = "paper",
    scene: Annotated[Path | None, typer.Option(help="Scene file; default: generated (--num-fruits) or the demo scene.")] = None,
    num_fruits: Annotated[int | None, typer.Option(help="Generate a scene with this many fruits.")] = None,
    kind: Annotated[str, typer.Option(help="Generated scene: uniform or clustered.")] = "uniform",
    dynamic: Annotated[bool, typer.Option(help="Fruits may need two attempts (p = 0.2, Sec. 4.2.2).")] = False,
    late: Annotated[float, typer.Option(help="Fraction of fruits detected during the run.")] = 0.0,
    late_horizon: Annotated[float, typer.Option(help="Late detections come within this many seconds.")] = 100.0,
    noise: Annotated[float, typer.Option(help="Position noise of detections (m, per axis).")] = 0.0,
    planner: Annotated[str, typer.Option(help="Planner of the session (online or *-replan).")] = "greedy",
    seed: Annotated[int, typer.Option(help="Seed of the scene and of the planner.")] = 0,
    speed: Annotated[float, typer.Option(help="1: real time, 10: ten times faster, 0: as fast as possible.")] = 0.0,
    max_fruits: Annotated[int, typer.Option(help="Fruit capacity of the session (0: the server's default).")] = 0,
    stream: Annotated[bool, typer.Option(help="Send the events over one Play stream (not a call each).")] = False,
    connect_timeout: Annotated[float, typer.Option(help="Seconds to wait for the server to answer at all.")] = 10.0,
    out: Annotated[Path | None, typer.Option(help="Write the run (metrics, picks, latencies) as JSON here.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the run as JSON on stdout.")] = False,
) -> None:
    """Play a robot from a scene against a planning session: detections, assignments, reports."""
    from harvestplan.online.robot import LocalClient, play, robot_scene
    from harvestplan.online.session import OnlineSession

    if (server is None) == (not in_process):
        raise HarvestPlanError("give --server host:port, or --in-process")
    if not connect_timeout > 0:
        raise HarvestPlanError(f"--connect-timeout must be more than 0 s, not {connect_timeout:g}")
    rb = get_robot(robot)
    sc = robot_scene(get_scene(scene, rb, num_fruits, seed, kind, dynamic), seed, late, late_horizon, noise)
    sid = session_id or f"robot-sim-{planner}-{seed}"
    client: LocalClient | ServiceClient
    if in_process:
        client = LocalClient(OnlineSession(rb, planner, seed=seed, max_fruits=max_fruits or max(sc.num_fruits, 1)))
    else:
        _need_grpc()
        from harvestplan.service.client import ServiceClient

        assert server is not None  # checked above: --server or --in-process
        client = ServiceClient(server, sid, token=token or os.environ.get("HARVESTPLAN_TOKEN"),
                               tls_ca=_read(tls_ca, "CA certificate"), stream=stream, connect_s=connect_timeout)
        client.create(robot=robot, planner=planner, seed=seed, max_fruits=max_fruits)
        remote = client
    with console.status(f"playing {sc.num_fruits} fruits against {planner}"):
        run = play(client, rb, sc, speed=speed)
    if not in_process:
        remote.close()
    lat = np.array(run.latencies_s) * 1e3
    summary = {**run.result.to_dict(), "session_id": sid, "planner": planner, "seed": seed,
               "picks": [list(p) for p in run.picks], "decisions": len(run.assignments),
               "latency_ms_p50": float(np.percentile(lat, 50)) if lat.size else 0.0,
               "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else 0.0}
    if out is not None:
        atomic_write_text(out, json.dumps(summary, indent=1))
    if json_out:
        emit_json("robot-sim-run", summary)
    else:
        out_console.print(run.result.summary())
        out_console.print(f"decision latency p50 {summary['latency_ms_p50']:.2f} ms, p99 {summary['latency_ms_p99']:.2f} ms")


def register(app: typer.Typer) -> None:
    """Add the commands to the app."""
    app.command()(serve)
    app.command("robot-sim")(robot_sim)
