"""Jobs on a Ray cluster (``--ray``): the same records as in process, and clear errors when the cluster fails."""

from __future__ import annotations

import json
import socket
import sys
import types

import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.jobs import Job, _check_reachable, run_job, run_jobs

JOBS = [Job("paper", 8, seed, "nearest", seed) for seed in (0, 1, 2)]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_unreachable_address_fails_fast_with_the_fix():
    """A host:port nobody listens on is refused at once, naming `ray start --head` (Ray would retry for minutes)."""
    with pytest.raises(HarvestPlanError, match=r"no Ray cluster answers at .*ray start --head"):
        _check_reachable(f"127.0.0.1:{_closed_port()}", timeout_s=1.0)


def _fake_ray(fail_seed: int) -> types.ModuleType:
    """A stand-in for the ``ray`` module whose tasks run at once; the job of ``fail_seed`` fails as a Ray task does."""
    ray = types.ModuleType("ray")

    class RayError(Exception):
        pass

    class Ref:
        def __init__(self, fn, job):
            self.fn, self.job = fn, job

    ray.exceptions = types.SimpleNamespace(RayError=RayError)  # type: ignore[attr-defined]
    ray.init = lambda **kw: ray.__dict__.setdefault("init_kw", kw)  # type: ignore[attr-defined]
    ray.remote = lambda fn: types.SimpleNamespace(remote=lambda job: Ref(fn, job))  # type: ignore[attr-defined]
    ray.wait = lambda pending, num_returns: (pending[:1], pending[1:])  # type: ignore[attr-defined]

    def get(ref):
        if ref.job.layout_seed == fail_seed:
            raise RayError("ray::run_job() failed\nModuleNotFoundError: No module named 'numba'")
        return ref.fn(ref.job)

    ray.get = get  # type: ignore[attr-defined]
    return ray


def test_failed_task_is_one_line_error_and_keeps_finished_jobs(tmp_path, monkeypatch):
    """A task that fails on the cluster gives a one-line error with its cause; the jobs before it stay cached."""
    fake = _fake_ray(fail_seed=1)
    monkeypatch.setitem(sys.modules, "ray", fake)
    cache = tmp_path / "jobs.jsonl"
    with pytest.raises(HarvestPlanError, match=r"a job failed on the Ray cluster \(ModuleNotFoundError: No module named 'numba'\)") as err:
        run_jobs(JOBS, cache=cache, ray_address="auto")
    assert "\n" not in str(err.value)
    kept = [json.loads(line)["key"] for line in cache.read_text().splitlines()]
    assert kept == [JOBS[0].key]
    assert fake.init_kw["runtime_env"]["py_modules"][0].endswith("harvestplan")  # the driver's code is shipped


def test_records_on_a_real_local_cluster_equal_in_process():
    """With Ray installed, jobs on a local Ray instance give the records a run in this process gives."""
    ray = pytest.importorskip("ray")
    try:
        remote = run_jobs(JOBS, ray_address="local")
    finally:
        ray.shutdown()
    here = [run_job(j) for j in JOBS]

    def simulated(recs):  # everything but the measured planning time
        return [{k: v for k, v in r["metrics"].items() if k != "planning_time_s"} for r in recs]

    assert simulated(remote) == simulated(here)
    assert [r["queues"] for r in remote] == [r["queues"] for r in here]
