"""bench_quality's dynamic rows: the replanning planners at work stops give the same run twice."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from bench_quality import REPLAN_S, iterations_for, replanner  # noqa: E402

from harvestplan.scene.generators import make_scene, with_retries  # noqa: E402


@pytest.mark.parametrize("planner", sorted(REPLAN_S))
def test_a_dynamic_run_at_work_stops_repeats_exactly(paper, planner: str) -> None:
    """The first plan and every replan stop on iterations: two runs replan alike and give the same makespan."""
    scene = with_retries(make_scene(paper, 12, np.random.default_rng(7), "overlap"), np.random.default_rng(8))
    runs = [replanner(planner, {"first_iterations": 6, "replan_iterations": 2, "sample_batches": 1}, {}).solve(paper, scene, seed=0)
            for _ in range(2)]
    assert runs[0].result.remaining == 0 and runs[0].info["replans"] >= 1
    assert runs[0].result.makespan_s == runs[1].result.makespan_s and runs[0].plan == runs[1].plan


def test_iterations_for_spends_the_cpu_left_after_the_fixed_cost() -> None:
    """Iterations = (CPU-s - fixed cost) / cost per iteration, interpolated between sizes, at least one."""
    cost = {25: (0.1, 1.0), 100: (0.4, 4.0)}
    assert iterations_for(cost, 25, 1.1) == 1000
    assert iterations_for(cost, 50, 1.2) == 500  # log-log: fixed 0.2 s, 2 ms per iteration at 50 fruits
    assert iterations_for(cost, 25, 0.05) == 1
