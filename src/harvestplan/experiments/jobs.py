"""Experiment jobs (scene x planner x seed): run them in parallel, resumably, reproducibly.

A :class:`Job` names everything that determines its outcome: the robot, how the scene is
made (size, generator, layout seed, dynamic setting) and the planner with its seed and time
budget. :func:`run_job` builds the scene and runs the planner in the one simulator.
:func:`run_jobs` runs many jobs over all cores (or on a Ray cluster), appends each finished
job to a JSON-lines cache so an interrupted sweep resumes where it stopped, and returns the
results in job order, so identical seeds give identical tables whatever the scheduling.

The planner's code and learned policy are not in the key; each record says what made it
(``made_by``: version, git commit, the policy's checksum and step), and
:func:`harvestplan.experiments.reproduce.reproduce` reruns a record whose policy has changed.
"""

from __future__ import annotations

import functools
import json
import logging
import os
import subprocess
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from harvestplan import seeds
from harvestplan.errors import HarvestPlanError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Job:
    """One planner run on one generated scene.

    Attributes:
        robot: Built-in robot name or TOML path.
        num_fruits: Scene size.
        layout_seed: Seed of the fruit layout.
        planner: Registry name.
        planner_seed: Seed of the planner.
        kind: Scene generator (uniform, clustered).
        setting: ``static``; ``retries:P`` (each fruit needs 2 attempts w.p. P, the paper's
            dynamic scene); ``fail:P`` (each attempt fails w.p. P); ``noise:S`` (planners see
            positions with Gaussian noise S metres).
        stop: Stopping rule of search planners as ``--stop`` text (for example
            ``"runtime=5"`` or ``"iterations=500"``; None: the planner's default).
    """

    robot: str
    num_fruits: int
    layout_seed: int
    planner: str
    planner_seed: int = 0
    kind: str = "uniform"
    setting: str = "static"
    stop: str | None = None

    @property
    def key(self) -> str:
        """A stable identifier (used by the resume cache)."""
        return json.dumps(asdict(self), sort_keys=True)


def make_job_scene(job: Job):  # noqa: ANN201 - Scene
    """The scene of ``job``: the same layout for every planner and setting with the same seed."""
    from harvestplan.robot.io import load_robot
    from harvestplan.scene import generators as gen

    robot = load_robot(job.robot)
    scene = gen.make_scene(robot, job.num_fruits, seeds.job_layout_rng(job.layout_seed, job.num_fruits), job.kind)
    rng = seeds.job_dynamics_rng(job.layout_seed, job.num_fruits)
    name, _, arg = job.setting.partition(":")
    arg, _, draw = arg.partition("#")  # "retries:0.2#1": the same layout, failure draw 1 (Table 3's rounds)
    if draw:
        rng = seeds.job_draw_rng(job.layout_seed, job.num_fruits, int(draw))
    if name == "retries":
        scene = gen.with_retries(scene, rng, float(arg))
    elif name == "fail":
        scene = gen.with_success_probability(scene, rng, 1.0 - float(arg)) if float(arg) > 0 else scene
    elif name == "noise":
        scene = gen.with_position_noise(scene, rng, float(arg))
    elif name != "static":
        raise HarvestPlanError(f"unknown job setting {job.setting!r}; use static, retries:P, fail:P or noise:S")
    return robot, scene.with_(name=f"{job.kind}-{job.num_fruits}-layout{job.layout_seed}-{job.setting}")


def run_job(job: Job) -> dict[str, Any]:
    """Run one job; returns its metrics (no trace), plan queues and lower bound."""
    from harvestplan.planners.registry import get_planner
    from harvestplan.planners.stop import parse_stop

    robot, scene = make_job_scene(job)
    stop = None if job.stop is None else parse_stop(job.stop)
    planner = get_planner(job.planner)
    out = planner.solve(robot, scene, seed=job.planner_seed, stop=stop)
    from harvestplan.sim.breakdown import concurrent_rp_s, pick_breakdown
    from harvestplan.sim.energy import motion_energy

    metrics = out.result.to_dict()
    tr = out.result.trace
    return {"job": asdict(job), "key": job.key, "metrics": metrics, "lower_bound_s": out.lower_bound_s,
            "queues": [list(map(list, q)) for q in out.plan.queues],
            "pick_breakdown": pick_breakdown(tr) if tr is not None else [],
            "energy_motion_wh": motion_energy(tr, out.result.makespan_s) if tr is not None else {},
            "rp_rp_s": concurrent_rp_s(tr) if tr is not None else None, "fitness_s": out.info.get("fitness_s"),
            "generations": out.info.get("generations"), "made_by": made_by(planner)}


@functools.lru_cache(maxsize=1)
def _code_version() -> dict[str, Any]:
    """harvestplan's version and, in a git checkout, its commit (with ``+dirty`` for local changes)."""
    from harvestplan._version import __version__

    root = Path(__file__).resolve().parents[3]
    out: dict[str, Any] = {"harvestplan": __version__}
    if (root / ".git").exists():
        try:
            head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                                  text=True, timeout=10, check=True).stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "src"],
                                   capture_output=True, text=True, timeout=10, check=True).stdout.strip()
            out["commit"] = head + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            pass  # no git: the version alone
    return out


def made_by(planner: Any) -> dict[str, Any]:
    """What made a job's result: the code's version and commit, and the planner's :meth:`provenance`."""
    return {**_code_version(), **planner.provenance()}


def stale(rec: dict[str, Any], current: dict[str, dict[str, Any]]) -> bool:
    """Whether a cached record was made by another policy than its planner has now.

    ``current`` maps planner names to today's :meth:`~harvestplan.planners.base.Planner.provenance`.
    Code changes are not detected (the record names its commit; ``reproduce --rerun`` reruns them).
    """
    now = current.get(rec.get("job", {}).get("planner", ""), {})
    had = rec.get("made_by") or {}
    return any(had.get(k) != v for k, v in now.items())


def _init_worker() -> None:
    """One torch thread per worker process (the pool already uses every core), without importing torch.

    PyTorch reads ``OMP_NUM_THREADS`` when it is first imported, so a worker whose jobs never run a
    learned planner (a row sweep, the GAs) does not pay for loading it.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    torch = sys.modules.get("torch")
    if torch is not None:  # pragma: no cover - a fresh spawned worker has not imported it
        torch.set_num_threads(1)


def migrate_record(rec: dict[str, Any]) -> dict[str, Any]:
    """A cached record of an older version, re-keyed to today's :class:`Job` fields (the same job).

    Before the stop rules a job had ``time_budget_s`` (seconds for anytime planners, None: the
    planner's default); ``stop = "runtime=S"`` is that budget as a stopping rule, so the
    record's outcome stands. Records of today's format come back unchanged.
    """
    job = rec.get("job")
    if not isinstance(job, dict) or "time_budget_s" not in job or "stop" in job:
        return rec
    if not set(job) - {"time_budget_s"} <= {f.name for f in fields(Job)}:
        return rec  # another kind of job (a row sweep's RowJob keeps its time_budget_s): not this migration's
    job = dict(job)
    budget = job.pop("time_budget_s")
    job["stop"] = None if budget is None else f"runtime={float(budget):g}"
    new = Job(**job)
    return {**rec, "job": asdict(new), "key": new.key}


def _read_cache(path: Path | None) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if path is None or not path.exists():
        return done
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short by an interruption: that job runs again
        if isinstance(rec, dict) and "key" in rec:
            rec = migrate_record(rec)
            done[rec["key"]] = rec
    return done


def rewrite_cache(path: Path, drop: Callable[[dict[str, Any]], bool] | None = None) -> tuple[int, int]:
    """Rewrite a cache file in today's format (atomically), leaving out the records ``drop`` selects.

    Returns (records kept, records dropped). Used to migrate an old cache in place and to make
    chosen jobs run again (for example every job of a planner whose code or policy changed).
    """
    from harvestplan.util.files import atomic_write_text

    recs = list(_read_cache(path).values())
    kept = [r for r in recs if drop is None or not drop(r)]
    atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in kept))
    return len(kept), len(recs) - len(kept)


def _append(path: Path | None, rec: dict[str, Any]) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("ab") as fh:
        if fh.tell() > 0:
            with path.open("rb") as tail:
                tail.seek(-1, os.SEEK_END)
                if tail.read(1) != b"\n":
                    fh.write(b"\n")  # a line cut short by an interruption stays on its own
        fh.write((json.dumps(rec) + "\n").encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())


def run_jobs(jobs: Iterable[Any], *, workers: int | None = None, cache: Path | None = None,
             ray_address: str | None = None, progress: Callable[[int, int], None] | None = None,
             runner: Callable[[Any], dict[str, Any]] = run_job) -> list[dict[str, Any]]:
    """Run ``jobs`` (skipping those already in ``cache``) and return results in job order.

    Args:
        jobs: The jobs (hashable, with a stable ``key``); duplicates run once.
        workers: Processes (default: all cores); 1 runs in this process.
        cache: JSON-lines file of finished jobs, appended as they finish (resume support).
        ray_address: Run on an existing Ray cluster instead (``pip install 'harvestplan[ray]'``).
        progress: Called with (finished, total) after each job.
        runner: A module-level function running one job to a record with its ``key``
            (default :func:`run_job`; row sweeps pass ``harvestplan.experiments.rows.run_row_job``).
    """
    jobs = list(dict.fromkeys(jobs))
    done = _read_cache(cache)
    todo = [j for j in jobs if j.key not in done]
    total, finished = len(jobs), len(jobs) - len(todo)
    if progress:
        progress(finished, total)

    def record(rec: dict[str, Any]) -> None:
        nonlocal finished
        done[rec["key"]] = rec
        _append(cache, rec)
        finished += 1
        if progress:
            progress(finished, total)

    if ray_address is not None:
        _run_on_ray(todo, ray_address, record, runner)
    elif (workers or os.cpu_count() or 1) <= 1 or len(todo) <= 1:
        for j in todo:
            record(runner(j))
    else:
        with ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=get_context("spawn"),
                                 initializer=_init_worker) as pool:
            futures = [pool.submit(runner, j) for j in todo]
            for fut in as_completed(futures):
                record(fut.result())
    return [done[j.key] for j in jobs]


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast with a clear error when a ``host:port`` Ray address does not answer (Ray itself retries for minutes)."""
    import socket

    host, sep, port = address.rpartition(":")
    if "://" in address or not sep or not port.isdigit():
        return  # "auto", "local", "ray://..." (client mode): left to Ray
    try:
        socket.create_connection((host.strip("[]") or "127.0.0.1", int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise HarvestPlanError(f"no Ray cluster answers at {address!r} ({exc.strerror or exc}); start one with "
                               "`ray start --head` and pass the address it prints") from None


def _run_on_ray(jobs: list[Any], address: str, record: Callable[[dict[str, Any]], None],
                runner: Callable[[Any], dict[str, Any]] = run_job) -> None:
    """Run ``jobs`` as Ray tasks on the cluster at ``address``, recording each as it finishes.

    The driver's own ``harvestplan`` package is shipped to the workers (Ray's ``py_modules``
    runtime environment), so every job runs the code that names itself in the record's
    ``made_by``; the nodes need harvestplan's dependencies (``pip install 'harvestplan[ray]'``).
    """
    try:
        import ray
    except ImportError:
        raise HarvestPlanError("--ray needs Ray: pip install 'harvestplan[ray]'") from None
    _check_reachable(address)
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False,
                 runtime_env={"py_modules": [str(Path(__file__).resolve().parents[1])],
                              "excludes": ["__pycache__/", "*.nbi", "*.nbc"]})
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise HarvestPlanError(f"cannot connect to the Ray cluster at {address!r} ({exc}); start it with "
                               "`ray start --head` and pass the address it prints") from None
    remote = ray.remote(runner)
    pending = [remote.remote(j) for j in jobs]
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        try:
            rec = ray.get(ready[0])
        except ray.exceptions.RayError as exc:
            first = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
            raise HarvestPlanError(f"a job failed on the Ray cluster ({first}); the finished jobs are kept in the "
                                   "cache: fix the cluster (every node needs harvestplan's dependencies) and "
                                   "run the same command again") from None
        record(rec)
