"""The kernel shim: compiled (numba) and interpreted (no numba) kernels give bit-identical results."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from harvestplan.util.jit import borrow, borrow_flat

# the comparisons need the compiled side (the [fast] extra); the core CI step runs the other alone
needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="needs numba ([fast] extra)")

# hide numba as the core install would (an import of it raises ImportError), then print outcomes()
_PURE = """
import json, sys
sys.modules["numba"] = None
sys.path.insert(0, {here!r})
import test_jit
from harvestplan.util import jit
assert not jit.compiled()
print(json.dumps(test_jit.outcomes()))
"""


def _plan_record(sol: Any) -> list[Any]:  # noqa: ANN401 - a harvestplan Solution
    return [sol.makespan_s, [[list(p) for p in g] for g in sol.plan.queues], sol.result.remaining]


def outcomes() -> dict[str, Any]:
    """Makespans and plans of the planners and the simulator on small scenes (run both ways)."""
    import gymnasium as gym

    import harvestplan as hp
    from harvestplan.planners.stop import MaxEvaluations, MaxIterations
    from harvestplan.scene.generators import uniform_scene, with_retries
    from harvestplan.sim.plan import FastPlanEvaluator, execute_plan

    robot = hp.load_robot("paper")
    scene = uniform_scene(robot, 12, np.random.default_rng(3))
    out: dict[str, Any] = {}
    out["greedy"] = _plan_record(hp.solve(robot, scene, planner="greedy", seed=0))
    out["greedy-plan"] = _plan_record(hp.solve(robot, scene, planner="greedy-plan", seed=0))
    out["lns"] = _plan_record(hp.solve(robot, scene, planner="lns", seed=1, stop=MaxIterations(4)))
    out["sim-ga"] = _plan_record(hp.solve(robot, scene, planner="sim-ga", seed=2, stop=MaxIterations(3), population=8))
    out["tao-ga"] = _plan_record(hp.solve(robot, scene, planner="tao-ga", seed=2, stop=MaxIterations(3), population=8))
    small = uniform_scene(robot, 5, np.random.default_rng(4))
    out["exact"] = _plan_record(hp.solve(robot, small, planner="exact", seed=0, stop=MaxEvaluations(20000), chunk_nodes=2000))
    apple12 = hp.load_robot("apple12")
    out["greedy-apple12"] = _plan_record(hp.solve(apple12, uniform_scene(apple12, 16, np.random.default_rng(5)),
                                                  planner="greedy", seed=0))
    dynamic = with_retries(scene, np.random.default_rng(6), 0.5)
    plan = hp.solve(robot, scene, planner="nearest", seed=0).plan
    res = execute_plan(robot, dynamic, plan)
    out["simulator"] = [res.makespan_s, res.remaining, res.to_dict()["pick_times_s"],
                        FastPlanEvaluator(robot, dynamic).evaluate(plan)[0]]
    env = gym.make("harvestplan/MultiArmHarvest-v0")
    obs, info = env.reset(seed=7)
    rng, steps = np.random.default_rng(7), []
    for _ in range(6):
        valid = np.flatnonzero(info["action_mask"])
        obs, reward, done, trunc, info = env.step(int(rng.choice(valid)))
        steps.append([float(reward), float(obs.astype(np.float64).sum()), bool(done)])
        if done:
            break
    out["game"] = steps
    return out


@pytest.fixture(scope="module")
def pure_outcomes() -> dict[str, Any]:
    """outcomes() in a subprocess where numba cannot be imported."""
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("NUMBA_DISABLE_JIT", None)
    proc = subprocess.run([sys.executable, "-c", _PURE.format(here=str(Path(__file__).resolve().parent))],
                          env=env, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "pip install 'harvestplan[fast]'" in proc.stderr  # the one-time warning, logged
    assert proc.stderr.count("run as plain Python") == 1
    return json.loads(proc.stdout.strip().splitlines()[-1])


@needs_numba
def test_pure_python_kernels_are_bit_identical(pure_outcomes: dict[str, Any]) -> None:
    """Every planner's plan and makespan, the simulator and the game are the same bits without numba."""
    from harvestplan.util import jit

    assert jit.compiled()
    compiled = json.loads(json.dumps(outcomes()))  # the same JSON round trip as the subprocess's
    assert set(pure_outcomes) == set(compiled)
    for key, value in compiled.items():
        assert pure_outcomes[key] == value, key


def test_shim_without_numba_returns_the_function(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without numba both decorator forms return the function itself; compiled() is False."""
    from harvestplan.util import jit

    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(jit, "_warned", True)

    def f(x: int) -> int:
        return x + 1

    assert jit.njit(f) is f
    assert jit.njit(cache=True, inline="always")(f) is f
    assert jit.register_jitable(f) is f
    assert not jit.compiled()


def test_warm_up_is_a_no_op_when_interpreted(monkeypatch: pytest.MonkeyPatch) -> None:
    """warm_up() runs no registered warm-up (and drops them) when the kernels are interpreted."""
    from harvestplan.planners import warmup
    from harvestplan.util import jit

    calls: list[str] = []
    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(warmup, "_PENDING", [("test", lambda robot, scene: calls.append(scene.name))])
    warmup.warm_up()
    assert calls == [] and warmup._PENDING == []


def test_interpreted_random_is_per_thread_and_leaves_numpy_alone() -> None:
    """Interpreted, krandom draws numpy.random's legacy numbers, one state per thread, the global one untouched."""
    from harvestplan.util.jit import _PerThreadRandom

    rnd = _PerThreadRandom()
    np.random.seed(123)
    before = np.random.get_state()[1].copy()

    def draws() -> list[float]:
        rnd.seed(5)
        return [float(rnd.randint(10)) for _ in range(4)] + [rnd.random()]

    rnd.seed(5)
    mine = [float(rnd.randint(10)) for _ in range(2)]
    theirs: list[list[float]] = []
    worker = threading.Thread(target=lambda: theirs.append(draws()))
    worker.start()
    worker.join()
    mine += [float(rnd.randint(10)) for _ in range(2)] + [rnd.random()]  # continues where it was
    ref = np.random.RandomState(5)
    expected = [float(ref.randint(10)) for _ in range(4)] + [ref.random_sample()]
    assert mine == expected and theirs == [expected]
    assert np.array_equal(np.random.get_state()[1], before)


@needs_numba
def test_kernel_status_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    """kernel_status() names numba's version when compiled, else the [fast] extra to install."""
    from harvestplan.util import extras, jit

    assert extras.kernel_status().startswith("kernels compiled with numba ")
    monkeypatch.setattr(jit, "_numba", None)
    monkeypatch.setattr(jit, "WHY_INTERPRETED", "numba is not installed")
    assert extras.kernel_status() == ("kernels interpreted (numba is not installed; "
                                      "pip install 'harvestplan[fast]' compiles them)")


def _bump_borrowed(a: np.ndarray, b: np.ndarray) -> float:
    """Write through borrowed views of ``a`` (C-contiguous) and ``b`` (strided); the first view's sum."""
    v, w = borrow(a), borrow(b)
    v[1, 0] += 1.0
    w[0] += 2.0
    return float(v.sum())


@needs_numba
def test_borrowed_views_share_the_data_compiled_and_interpreted() -> None:
    """borrow() reads and writes its array's data, compiled (unowned view, or the array if strided) and interpreted."""
    from harvestplan.util.jit import njit

    for fn in (njit(_bump_borrowed), _bump_borrowed):
        a, b = np.arange(6.0).reshape(3, 2), np.zeros(4)[::2]
        assert fn(a, b) == 16.0 and a[1, 0] == 3.0 and b[0] == 2.0
    flags = np.ones((2, 2), dtype=np.bool_)
    assert borrow(flags) is flags  # interpreted (called from Python): the array itself


def _fill_flat(a: np.ndarray) -> float:
    """Write 0, 1, 2, ... through a flat borrowed view of ``a`` (C-contiguous); the view's last element."""
    v = borrow_flat(a)
    for i in range(v.shape[0]):
        v[i] = float(i)
    return float(v[v.shape[0] - 1])


@needs_numba
def test_flat_borrowed_views_cover_the_array_in_c_order() -> None:
    """borrow_flat() is a writable 1-D view of every element in C order, compiled and interpreted."""
    from harvestplan.util.jit import njit

    for fn in (njit(_fill_flat), _fill_flat):
        a = np.zeros((2, 3, 2))
        assert fn(a) == 11.0
        assert np.array_equal(a, np.arange(12.0).reshape(2, 3, 2))
