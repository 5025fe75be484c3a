"""The load benchmark's robots (benchmarks/load_robots.py): threads of one process or a process each, both exact."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from load_robots import run_robots  # noqa: E402
from service_load import agreement_line, plan_runs  # noqa: E402

from harvestplan.service import DEFAULT_SERVER  # noqa: E402

from .conftest import TOKEN  # noqa: E402


@pytest.fixture()
def server_kind() -> str:
    """The generators' tests need one server, the default one (the servers' own tests run on each)."""
    return DEFAULT_SERVER


@pytest.mark.parametrize("generator", ["threads", "processes"])
def test_robots_at_once_finish_and_agree_with_in_process(served, generator):
    """Three robots released together all finish, and each one's makespan and picks are its in-process run's."""
    groups = [[(f"gen-{generator}-{i}", 500 + i, 0.0)] for i in range(3)]
    marks, wall_s, _ = run_robots([served.address], TOKEN, groups, 8, 0.0, [os.getpid()], "greedy", (), generator)
    assert sorted(marks) == [f"gen-{generator}-{i}" for i in range(3)] and wall_s > 0
    assert all(r["next"] and r["makespan_s"] > 0 for r in marks.values())
    seeds = {sid: seed for g in groups for sid, seed, _ in g}
    assert agreement_line(marks, seeds, 8, "greedy").startswith("Service and in process agree (makespan and picks, "
                                                                 "3 scenes): 3 of 3 robots")


def test_plan_runs_compares_generators_against_one_baseline():
    """With both generators every round runs each start with each, after one single block (the shared baseline)."""
    runs = plan_runs(4, 6, ["together"], 20.0, rounds=2, generators=("threads", "processes"))
    assert [(name, gen) for name, gen, _ in runs] == [
        ("single", "threads"), ("together-threads", "threads"), ("together-processes", "processes")] * 2
    assert runs[1][2][0][0][0] == "together-threads-r0-0" and len(runs[0][2]) == 1
