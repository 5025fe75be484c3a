"""ppo-search's kicks: a plan's prefix replayed, its tail resampled by the policy, polished by the local search."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import ConfigError
from harvestplan.learning.policy_kicks import disagreements, kick, replay_prefix
from harvestplan.learning.search_planner import simulator_at
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.registry import get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.scene.generators import make_scene


def _state(paper, n: int, seed: int) -> PlanningState:  # noqa: ANN001
    return PlanningState.from_scene(paper, make_scene(paper, n, np.random.default_rng(seed), "clumps"))


def _policy_completion(paper, batch: int, temps: list[float], seed: int, steps_seen: list | None = None):  # noqa: ANN001, ANN202
    """A kick's ``complete(sim, pos, steps)``: ``batch`` ppo-search rollouts at ``temps`` (0: greedy), seeded."""
    planner = get_planner("ppo-search", batch=batch)
    runner = planner._runner_for(paper)
    rng = np.random.default_rng(seed)

    def complete(sim, pos, steps):  # noqa: ANN001, ANN202
        if steps_seen is not None:
            steps_seen.append(steps)
        return planner._rollouts(runner, sim, pos, np.array(temps), rng, False, steps)

    return complete, rng


def test_replaying_a_whole_plan_gives_its_makespan(paper) -> None:
    """replay_prefix over every decision ends the run at the plan's simulated makespan."""
    state = _state(paper, 12, 1)
    q = greedy_plan(state)[:3]
    sim, kept = replay_prefix(simulator_at(state), q, int(q[2].sum()))
    assert sim.done and sum(len(k) for k in kept) == int(q[2].sum())
    assert sim.makespan_s == pytest.approx(state.makespan(*q))


def test_a_prefix_keeps_the_plans_first_decisions_per_group(paper) -> None:
    """The first k replayed decisions are the head of each group's queue, k in all."""
    state = _state(paper, 12, 2)
    qf, qa, ql = greedy_plan(state)[:3]
    _, kept = replay_prefix(simulator_at(state), (qf, qa, ql), 5)
    assert sum(len(k) for k in kept) == 5
    for g, k in enumerate(kept):
        assert k == [(int(qf[g, i]), int(qa[g, i])) for i in range(len(k))]


def test_a_kick_completes_the_plan_over_every_fruit(paper) -> None:
    """A kick's plan covers every open fruit once, and its makespan is the simulator's."""
    state = _state(paper, 12, 3)
    q = greedy_plan(state)[:3]
    complete, rng = _policy_completion(paper, 3, [0.0, 1.0, 1.0], 0)
    ms, (qf, qa, ql) = kick(simulator_at(state), q, complete, state.pos, rng, 0.8, state.makespan)
    picked = sorted(int(f) for g in range(len(ql)) for f in qf[g, : ql[g]])
    assert picked == sorted(int(f) for f in state.open_fruits())
    assert ms == pytest.approx(state.makespan(qf, qa, ql))


def test_kicks_under_an_evaluation_budget_are_repeatable(paper) -> None:
    """With max_evaluations and kicks, the same seed gives the same plan; the kicks and their moves are counted."""
    scene = make_scene(paper, 14, np.random.default_rng(9), "uniform")
    p = get_planner("ppo-search", max_evaluations=300, batch=3, sample_batches=1, kicks=3, kick_moves=200)
    a, b = p.solve(paper, scene, seed=5), p.solve(paper, scene, seed=5)
    assert a.plan == b.plan and a.result.remaining == 0
    assert a.info["kicks"] == 3 and a.info["moves"] == 300 + 3 * 200
    assert a.info["predicted_makespan_s"] <= a.info["start_makespan_s"] + 1e-9


def test_bad_kick_options_are_config_errors() -> None:
    """Negative kicks, tiny kick budgets and cut or time shares outside (0, 1] are refused."""
    for opts in ({"kicks": -1}, {"kick_moves": 10}, {"kick_cut": 0.0}, {"kick_share": 1.0}):
        with pytest.raises(ConfigError, match="kick"):
            get_planner("ppo-search", **opts)


def test_kicks_under_a_time_budget_plan_every_fruit(paper) -> None:
    """With a time budget, the kicks run in their share of it and the plan still picks every fruit."""
    scene = make_scene(paper, 14, np.random.default_rng(10), "dense")
    r = get_planner("ppo-search", budget_s=0.3, batch=3, kicks=2, kick_moves=100).solve(paper, scene, seed=0)
    assert r.result.remaining == 0 and 0 <= r.info["kicks"] <= 2


def test_a_window_kick_keeps_the_plans_order_after_the_window(paper) -> None:
    """A kick with a window of 3 takes the policy's 3 decisions after the cut, then the plan's own queues, over every fruit."""
    state = _state(paper, 14, 4)
    q = greedy_plan(state)[:3]
    steps_seen: list[int] = []
    complete, rng = _policy_completion(paper, 2, [1.0, 1.0], 1, steps_seen)
    ms, (qf, qa, ql) = kick(simulator_at(state), q, complete, state.pos, rng, 0.5, state.makespan, window=3)
    assert steps_seen == [3]
    assert sorted(int(f) for g in range(len(ql)) for f in qf[g, : ql[g]]) == sorted(int(f) for f in state.open_fruits())
    assert ms == pytest.approx(state.makespan(qf, qa, ql))


def test_window_kicks_under_an_evaluation_budget_are_repeatable(paper) -> None:
    """ppo-search with window kicks gives the same plan for the same seed; a negative window is refused."""
    scene = make_scene(paper, 16, np.random.default_rng(5), "clumps")
    p = get_planner("ppo-search", max_evaluations=200, batch=2, sample_batches=0, kicks=3, kick_moves=100, kick_window=4)
    a, b = (p.solve(paper, scene, seed=3) for _ in range(2))
    assert a.result.makespan_s == b.result.makespan_s and a.info["kicks"] == 3 and a.result.remaining == 0
    with pytest.raises(ConfigError, match="kick_window"):
        get_planner("ppo-search", kick_window=-1)


def test_the_policys_own_greedy_plan_has_no_disagreements(paper) -> None:
    """disagreements() finds none on the policy's greedy rollout and some on another plan; disagree-cut kicks plan every fruit."""
    state = _state(paper, 14, 6)
    planner = get_planner("ppo-search", batch=2)
    runner = planner._runner_for(paper)
    base = simulator_at(state)
    own = planner._rollouts(runner, base, state.pos, np.zeros(1), np.random.default_rng(0), False)[0]

    def choice(sim):  # noqa: ANN001, ANN202
        f, arm = divmod(int(np.argmax(runner.logits([sim], state.pos)[0])), runner.M)
        return f, int(sim.grp_off[sim.deciding_group]) + arm

    assert disagreements(base, own, choice) == []
    other = planner._rollouts(runner, base, state.pos, np.full(1, 5.0), np.random.default_rng(1), False)[0]
    assert disagreements(base, other, choice)
    scene = make_scene(paper, 16, np.random.default_rng(7), "clumps")
    r = get_planner("ppo-search", max_evaluations=200, batch=2, sample_batches=0, kicks=2, kick_moves=100,
                    kick_window=3, kick_disagree=True).solve(paper, scene, seed=0)
    assert r.result.remaining == 0 and r.info["kicks"] == 2
