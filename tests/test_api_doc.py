"""The public API: docs/api.md's script runs as written, and the top level stays light."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import harvestplan as hp

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _script() -> str:
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## A script to copy", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_api_doc_script_runs_as_written(tmp_path):
    """The copyable script of docs/api.md runs in an empty folder and writes its files."""
    out = subprocess.run([sys.executable, "-c", _script()], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                         env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr[-2000:]
    assert "refused: planner 'greedy' has no option 'population'" in out.stdout
    assert {p.name for p in tmp_path.iterdir()} >= {"scene.csv", "plan.json", "gantt.png", "paths.png"}


def test_top_level_exports_what_a_script_needs():
    """Every name in harvestplan.__all__ resolves, lazily."""
    for name in hp.__all__:
        assert getattr(hp, name) is not None, name


def test_import_harvestplan_loads_no_heavy_module():
    """`import harvestplan` loads neither numba, matplotlib, torch, SB3 nor OR-Tools."""
    code = ("import sys, harvestplan; print(sorted(m for m in ('numba', 'matplotlib', 'torch', 'stable_baselines3', "
            "'ortools', 'jsonschema') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_solution_round_trips_through_its_plan_file(paper, scene25, tmp_path):
    """solve -> save -> simulate reproduces the makespan; to_dict carries the result schema."""
    sol = hp.solve(paper, scene25, planner="nearest", seed=3)
    path = sol.save(tmp_path / "p.json")
    assert hp.simulate(paper, scene25, path).makespan_s == sol.makespan_s
    assert sol.to_dict()["schema"] == "harvestplan.plan-result/1"
    assert sol.to_dict()["metrics"]["makespan_s"] == sol.makespan_s


def test_same_seed_same_plan(paper, scene25):
    """solve is reproducible: the same seed gives the same plan."""
    a = hp.solve(paper, scene25, planner="random", seed=5)
    b = hp.solve(paper, scene25, planner="random", seed=5)
    assert a.plan == b.plan and a.makespan_s == b.makespan_s


def test_stop_is_passed_to_planners_that_take_one(paper, scene25):
    """stop= reaches a planner whose factory takes `stop`; every other planner's solve takes it (non-search ones ignore it)."""
    from harvestplan.planners.registry import _REGISTRY, register_planner
    from harvestplan.planners.rules import NearestPlanner

    seen = []

    def factory(stop=None):
        seen.append(stop)
        return NearestPlanner()

    register_planner("test-stoppable", factory, "test planner taking a stopping rule")
    try:
        rule = object()
        hp.solve(paper, scene25, planner="test-stoppable", stop=rule)
        assert seen == [rule]
    finally:
        _REGISTRY.pop("test-stoppable")
    from harvestplan.planners.stop import MaxIterations

    assert hp.solve(paper, scene25, planner="nearest", stop=MaxIterations(1)).result.remaining == 0
