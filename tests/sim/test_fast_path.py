"""The compiled whole-plan path (FastPlanEvaluator) agrees with the reference path (execute_plan)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import clustered_scene, uniform_scene, with_retries
from harvestplan.sim.plan import FastPlanEvaluator, execute_plan

from sim_invariants import random_plan, random_scene, robot_for


@pytest.mark.parametrize("dynamic", [False, True])
def test_fast_equals_reference_on_many_scenes(dynamic: bool) -> None:
    """On 150 random scenes and plans each (static, dynamic), makespans agree to 1e-9, remaining exactly."""
    for seed in range(150):
        rng = np.random.default_rng(10_000 * int(dynamic) + seed)
        robot = robot_for(["paper", "apple12", "random"][seed % 3], rng)
        scene = random_scene(robot, rng, max_fruits=60, dynamic=dynamic)
        plan = random_plan(robot, scene, rng)
        ref = execute_plan(robot, scene, plan, record_trace=False)
        ms, remaining = FastPlanEvaluator(robot, scene).evaluate(plan)
        assert abs(ms - ref.makespan_s) <= 1e-9, (seed, ms, ref.makespan_s)
        assert remaining == ref.remaining


def test_evaluator_is_reusable() -> None:
    """One evaluator gives each plan the same makespan however many plans it ran in between."""
    r = paper_robot()
    rng = np.random.default_rng(0)
    scene = with_retries(clustered_scene(r, 50, rng), rng)
    ev = FastPlanEvaluator(r, scene)
    plans = [random_plan(r, scene, rng) for _ in range(20)]
    first = [ev.makespan(p) for p in plans]
    again = [ev.makespan(p) for p in reversed(plans)][::-1]
    assert first == again
    assert [ev.makespan_arrays(*p.to_arrays()) for p in plans] == first


_SCRIPT = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from sim_invariants import random_plan, robot_for
from harvestplan.scene.generators import uniform_scene, with_retries
from harvestplan.sim.plan import FastPlanEvaluator, execute_plan
out = []
for seed in range(3):
    rng = np.random.default_rng(seed)
    robot = robot_for(["paper", "apple12", "paper"][seed], rng)
    scene = with_retries(uniform_scene(robot, 25, rng), rng, 0.3)
    plan = random_plan(robot, scene, rng)
    out.append([FastPlanEvaluator(robot, scene).makespan(plan), execute_plan(robot, scene, plan).makespan_s])
print(json.dumps(out))
"""


def _compiled_makespans() -> list[list[float]]:
    out = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        robot = robot_for(["paper", "apple12", "paper"][seed], rng)
        scene = with_retries(uniform_scene(robot, 25, rng), rng, 0.3)
        plan = random_plan(robot, scene, rng)
        out.append([FastPlanEvaluator(robot, scene).makespan(plan), execute_plan(robot, scene, plan).makespan_s])
    return out


def test_pure_python_kernel_matches_compiled() -> None:
    """The kernel run as plain Python (NUMBA_DISABLE_JIT=1) gives the compiled makespans to 1e-9."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    script = _SCRIPT.format(tests=str(Path(__file__).resolve().parent))
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    pure = json.loads(proc.stdout.strip().splitlines()[-1])
    compiled = _compiled_makespans()
    assert np.allclose(np.array(pure), np.array(compiled), rtol=0.0, atol=1e-9)
    assert all(p > 0 for p, _ in pure)
