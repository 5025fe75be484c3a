"""The experiment runner: determinism, parallel = serial, resume, and the report."""

from __future__ import annotations

import json

import pytest

from harvestplan.experiments.jobs import Job, rewrite_cache, run_job, run_jobs, stale
from harvestplan.experiments.reproduce import reproduce
from harvestplan.experiments.suite import SuiteConfig

JOBS = [Job("paper", 12, seed, planner, seed) for seed in (0, 1) for planner in ("random", "nearest")]


def _strip(recs):
    return [{k: v for k, v in r.items() if k != "metrics"} | {"makespan": r["metrics"]["makespan_s"]} for r in recs]


def test_parallel_equals_serial(tmp_path):
    """Identical seeds give identical results in one process and in a process pool."""
    serial = run_jobs(JOBS, workers=1)
    parallel = run_jobs(JOBS, workers=2)
    assert _strip(serial) == _strip(parallel)


def test_resume_skips_finished_jobs(tmp_path):
    """Jobs in the cache are not run again; a line cut by an interruption is run again."""
    cache = tmp_path / "jobs.jsonl"
    first = run_jobs(JOBS[:2], workers=1, cache=cache)
    with cache.open("a") as fh:
        fh.write('{"key": "cut sho')  # an interrupted write
    seen = []
    again = run_jobs(JOBS, workers=1, cache=cache, progress=lambda d, t: seen.append((d, t)))
    assert seen[0] == (2, 4)  # two jobs already done when the run starts
    assert _strip(again[:2]) == _strip(first)
    lines = [json.loads(x) for x in cache.read_text().splitlines() if x.startswith('{"job"')]
    assert len(lines) == 4


def _never(job):  # noqa: ANN001, ANN202 - a runner that must not be called
    raise AssertionError(f"{job} ran although it was cached")


def test_a_cache_with_the_old_budget_field_is_reused(tmp_path):
    """A record keyed by ``time_budget_s`` (before the stop rules) serves the same job with ``stop = runtime=S``."""
    cache = tmp_path / "jobs.jsonl"
    job = Job("paper", 12, 0, "nearest", 0, stop="runtime=5")
    rec = run_jobs([job], workers=1)[0]
    old_job = {k: v for k, v in rec["job"].items() if k != "stop"} | {"time_budget_s": 5.0}
    cache.write_text(json.dumps(rec | {"job": old_job, "key": json.dumps(old_job, sort_keys=True)}) + "\n")
    again = run_jobs([job], workers=1, cache=cache, runner=_never)
    assert again[0]["metrics"]["makespan_s"] == rec["metrics"]["makespan_s"] and again[0]["key"] == job.key
    assert rewrite_cache(cache) == (1, 0) and json.loads(cache.read_text())["key"] == job.key  # migrated in place


def test_rewrite_cache_drops_the_chosen_planners(tmp_path):
    """Dropped records (a planner whose code changed) run again; the others stay cached."""
    cache = tmp_path / "jobs.jsonl"
    run_jobs(JOBS, workers=1, cache=cache)
    assert rewrite_cache(cache, lambda r: r["job"]["planner"] == "random") == (2, 2)
    ran = []
    run_jobs(JOBS, workers=1, cache=cache, runner=lambda j: ran.append(j.planner) or run_job(j))
    assert ran == ["random", "random"]


def test_records_say_what_made_them():
    """A record names the code's version and, for a learned planner, its policy's checksum and step."""
    pytest.importorskip("torch")
    from harvestplan.learning.policy_files import shipped_policy_path

    meta = json.loads(shipped_policy_path().with_suffix(".json").read_text())
    ppo = run_job(Job("paper", 12, 0, "ppo", 0))["made_by"]
    assert ppo["policy_weights_sha256"] == meta["weights_sha256"][:16] and ppo["policy_step"] == meta["step"]
    greedy = run_job(Job("paper", 12, 0, "greedy", 0))["made_by"]
    assert "harvestplan" in greedy and "policy_weights_sha256" not in greedy


def test_a_record_of_another_policy_is_stale():
    """A cached record is stale when its planner's policy changed (or it predates provenance), never otherwise."""
    now = {"ppo": {"policy_weights_sha256": "abc", "policy_step": 7}, "greedy": {}}
    rec = {"job": {"planner": "ppo"}, "made_by": {"commit": "x", "policy_weights_sha256": "abc", "policy_step": 7}}
    assert not stale(rec, now)
    assert stale(rec | {"made_by": {"policy_weights_sha256": "old", "policy_step": 7}}, now)
    assert stale({"job": {"planner": "ppo"}}, now)  # made before records named their policy
    assert not stale({"job": {"planner": "greedy"}}, now) and not stale({"job": {"planner": "gone"}}, now)


def test_tiny_suite_writes_report(tmp_path):
    """A tiny suite writes report.md with the paper's numbers beside ours, CSVs and figures."""
    cfg = SuiteConfig(paper_sizes=(25,), runs=2, rounds=2, paper_planners=("random", "nearest"), extra_planners=(),
                      scale_sizes=(10,), scale_layouts=1, scale_planners=("nearest",), many_arm_sizes=(12,),
                      many_arm_planners=("nearest",), fail_rates=(0.0, 0.3), fail_size=10, fail_planners=("nearest",),
                      noise_sigmas_m=(0.0, 0.02), noise_size=10, noise_planners=("nearest",))
    path = reproduce(tmp_path, cfg, workers=1)
    text = path.read_text()
    assert "Table 2" in text and "265.20" in text  # the paper's random mean beside ours
    assert "Table 3" in text and "Table 5" in text
    assert "- made by: " in text and "records)" in text  # the commits (or version) behind the records
    for name in ("table2_static.csv", "table3_dynamic.csv", "beyond_scale.png", "beyond_failure_makespan.png",
                 "beyond_noise.csv", "beyond_many_arm.csv"):
        assert (tmp_path / name).is_file(), name


def test_four_layouts_paired_comparison():
    """The arms compare layout by layout: mean difference, its standard error, and the wins of the first arm."""
    from harvestplan.experiments.four_layouts import paired

    d = paired([10.0, 12.0, 9.0, 11.0], [11.0, 12.5, 10.0, 10.0])
    assert d["mean_s"] == -0.375 and d["a_better"] == 3 and d["layouts"] == 4
    assert abs(d["se_s"] - 0.4732) < 1e-3


def test_pool_workers_start_without_torch():
    """A job worker's start-up sets one torch thread through OMP_NUM_THREADS and does not import torch."""
    import subprocess
    import sys

    code = ("import os, sys; os.environ.pop('OMP_NUM_THREADS', None); from harvestplan.experiments.jobs import "
            "_init_worker; _init_worker(); print('torch' in sys.modules, os.environ['OMP_NUM_THREADS'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "1"]
