"""The env takes all timing from the simulator: same decisions, same makespan and metrics."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.game import MultiArmHarvestEnv, RewardConfig
from harvestplan.scene.generators import uniform_scene, with_retries
from harvestplan.sim.plan import Plan, execute_plan
from harvestplan.sim.simulator import Simulator

from game_helpers import masked_random_action


def _play(env: MultiArmHarvestEnv, scene, seed: int) -> tuple[list[tuple[int, int, int, int]], float, dict]:
    """Random masked episode on ``scene``; returns (group, fruit, arm_local, arm_id) decisions, return, last info."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed, options={"scene": scene})
    decisions, ret, done, info = [], 0.0, False, {}
    while not done:
        _, r, term, trunc, info = env.step(masked_random_action(env, rng))
        ret += r
        decisions.append((info["group"], info["fruit_id"], info["arm_local"], info["arm_id"]))
        done = term or trunc
    return decisions, ret, info


@pytest.mark.parametrize("dynamic", [False, True])
def test_env_makespan_equals_simulator_and_execute_plan(paper, dynamic):
    """Replaying the env's decisions on a fresh Simulator and via execute_plan gives its makespan."""
    scene = uniform_scene(paper, 20, np.random.default_rng(5))
    if dynamic:
        scene = with_retries(scene, np.random.default_rng(6), 0.5)
    env = MultiArmHarvestEnv(num_fruits=20, n_max=24, extra_features=True)
    for seed in range(3):
        decisions, _, info = _play(env, scene, seed)
        sim = Simulator(paper, scene, record_trace=False)
        for g, f, arm_local, _ in decisions:
            assert sim.deciding_group == g
            sim.decide(f, arm_local)
        assert sim.done
        ref = sim.result().to_dict()
        assert info["metrics"] == ref
        queues = [[(f, a) for g2, f, _, a in decisions if g2 == g] for g in range(paper.num_groups)]
        planned = execute_plan(paper, scene, Plan.from_lists(queues), record_trace=False)
        assert planned.makespan_s == pytest.approx(info["metrics"]["makespan_s"], abs=1e-9)
        assert planned.picked == info["metrics"]["picked"]


def test_time_rewards_sum_to_minus_scaled_makespan(paper, scene25):
    """With makespan_only rewards the return is -0.1 * makespan + 100."""
    env = MultiArmHarvestEnv(num_fruits=25, n_max=25, reward=RewardConfig.makespan_only())
    _, ret, info = _play(env, scene25, 0)
    assert ret == pytest.approx(-0.1 * info["metrics"]["makespan_s"] + 100.0, abs=1e-9)


def test_default_return_decomposes_into_terms(scene25):
    """The default return equals the sum of its info terms, exploration counts each fruit once."""
    env = MultiArmHarvestEnv(num_fruits=25, n_max=25)
    rng = np.random.default_rng(1)
    env.reset(seed=1, options={"scene": scene25})
    totals: dict[str, float] = {}
    ret, done = 0.0, False
    while not done:
        _, r, term, trunc, info = env.step(masked_random_action(env, rng))
        ret += r
        for k in ("r_time", "r_exploration", "r_conflict", "r_pass", "r_harvested", "r_truncation"):
            totals[k] = totals.get(k, 0.0) + info[k]
        done = term or trunc
    assert ret == pytest.approx(sum(totals.values()))
    assert totals["r_time"] == pytest.approx(-0.1 * info["metrics"]["makespan_s"])
    assert totals["r_exploration"] == pytest.approx(0.05 * 25)
    assert totals["r_conflict"] <= 0.0


def test_record_trace_gives_full_metrics(scene25):
    """With record_trace the end-of-episode metrics carry energy and per-group busy time."""
    env = MultiArmHarvestEnv(num_fruits=25, n_max=25, record_trace=True)
    _, _, info = _play(env, scene25, 2)
    m = info["metrics"]
    assert np.isfinite(m["energy_wh"]) and len(m["group_busy_s"]) == 2
