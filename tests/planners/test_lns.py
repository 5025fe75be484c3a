"""The local search's evaluation from snapshots, adaptive move weights and best's starts (planners/lns.py, move_weights.py, best.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners import best, lns
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.lns import LNSParams, improve
from harvestplan.planners.move_weights import adapt
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import MaxIterations
from harvestplan.robot.description import Robot
from harvestplan.scene.generators import make_scene


@pytest.mark.parametrize("family", ["uniform", "overlap"])
def test_resumed_evaluation_gives_the_same_search(robot: Robot, family: str) -> None:
    """With snapshots (resume) the search makes the same moves and returns the same plan as with full runs."""
    state = PlanningState.from_scene(robot, make_scene(robot, 30, np.random.default_rng(7), family))
    qf, qa, ql, _ = greedy_plan(state)
    runs = [improve(state, qf, qa, ql, np.random.default_rng(3), MaxIterations(6), LNSParams(resume=r), batch=40)
            for r in (False, True)]
    assert runs[0][3] == runs[1][3]
    for a, b in zip(runs[0][:3], runs[1][:3], strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("bad", [{"move_weights": (1.0,) * 3}, {"move_weights": (0.0,) * lns.NUM_MOVES},
                                 {"move_weights": (-1.0,) + (1.0,) * (lns.NUM_MOVES - 1)}, {"adapt_decay": 1.0},
                                 {"adapt_floor": 0.0}, {"descent_patience_per_fruit": -0.1}, {"near_k": 0},
                                 {"near_k_large": 0}])
def test_lns_params_reject_bad_values(bad: dict) -> None:
    """Wrong weights, decay, floor, patience or near-neighbour counts raise a HarvestPlanError naming the field."""
    with pytest.raises(HarvestPlanError, match=next(iter(bad)).split("_")[0]):
        LNSParams(**bad)


@pytest.mark.parametrize(("fruits", "same"), [(30, True), (70, False)])
def test_near_k_large_acts_only_on_large_plans(robot: Robot, fruits: int, same: bool) -> None:
    """Below aligned_min_fruits picks near_k_large does not change the search; above it, it does."""
    state = PlanningState.from_scene(robot, make_scene(robot, fruits, np.random.default_rng(11), "overlap"))
    qf, qa, ql, _ = greedy_plan(state)
    runs = [improve(state, qf, qa, ql, np.random.default_rng(2), MaxIterations(4), LNSParams(near_k_large=k),
                    batch=50) for k in (8, 16)]
    assert all(np.array_equal(a, b) for a, b in zip(runs[0][:3], runs[1][:3], strict=True)) == same


def test_adapt_favours_the_kind_with_more_gain_per_evaluation() -> None:
    """The kind with the best decayed gain per evaluation gets the full weight; the others keep the floor."""
    p = LNSParams(move_weights=(1.0,) * lns.NUM_MOVES, adapt_decay=0.5, adapt_floor=0.1)
    score, stats = np.zeros((lns.NUM_MOVES, 2)), np.zeros((lns.NUM_MOVES, 2))
    stats[:, 0] = 10.0
    stats[1, 1], stats[5, 1] = 2.0, 1.0
    w = adapt(p, score, stats)
    assert w[1] == pytest.approx(1.0) and w[5] == pytest.approx(0.1 + 0.9 * 0.5)
    assert w[0] == pytest.approx(0.1) and not stats.any()  # the batch's stats are consumed


def test_best_skips_the_ga_starts_on_large_scenes(robot: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    """Above ga_max_fruits the GA starts are not run: the start is the greedy portfolio's plan."""
    from harvestplan.planners.sim_ga import SimGAPlanner
    from harvestplan.planners.tao_ga import TaoGAPlanner

    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("a GA start ran")

    monkeypatch.setattr(TaoGAPlanner, "plan_state", fail)
    monkeypatch.setattr(SimGAPlanner, "plan_state", fail)
    state = PlanningState.from_scene(robot, make_scene(robot, 12, np.random.default_rng(2), "uniform"))
    qf, qa, ql = best.BestPlanner(ga_max_fruits=10).start(state, np.random.default_rng(0), MaxIterations(3))
    portfolio = best.greedy_portfolio(state, best.BEST_LOOKAHEADS)
    assert state.makespan(qf, qa, ql) == portfolio[3]  # the greedy portfolio's plan, no GA start


def test_best_races_its_starts_within_one_evaluation_budget(robot: Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    """With several starts each gets a share of the stop and the winner the rest: one budget, no more."""
    from harvestplan.planners.stop import MaxEvaluations

    calls: list[int] = []
    real = best.improve

    def counting(*args: object, **kwargs: object) -> object:
        out = real(*args, **kwargs)
        calls.append(out[4])
        return out

    monkeypatch.setattr(best, "improve", counting)
    state = PlanningState.from_scene(robot, make_scene(robot, 14, np.random.default_rng(4), "overlap"))
    stop = MaxEvaluations(3000)
    plan, info = best.BestPlanner(ga_generations=5).plan_state(state, np.random.default_rng(0), stop)
    assert len(calls) == info["starts"] + 1 and info["starts"] > 1  # one race run per start, then the winner's
    assert 3000 <= stop.evaluations < 3000 + len(calls) * 100 * 20  # one budget (each phase may overshoot by a batch)
    assert info["predicted_makespan_s"] <= info["start_makespan_s"] + 1e-9
    assert state.makespan(*plan.to_arrays()) == pytest.approx(info["predicted_makespan_s"])


def test_best_with_one_start_is_the_plain_search(robot: Robot) -> None:
    """Without the race (race_share 0) and with one start, best is its start plus one LNS run: same plan both ways."""
    state = PlanningState.from_scene(robot, make_scene(robot, 12, np.random.default_rng(2), "uniform"))
    plans = [best.BestPlanner(ga_max_fruits=10, race_share=r, large_starts=1).plan_state(
        state, np.random.default_rng(1), MaxIterations(4))[0] for r in (0.0, 0.3)]
    assert plans[0].to_arrays()[2].tolist() == plans[1].to_arrays()[2].tolist()
    assert all(np.array_equal(a, b) for a, b in zip(plans[0].to_arrays(), plans[1].to_arrays(), strict=True))


def test_best_rejects_a_bad_race_share() -> None:
    """A race share outside [0, 1) or fewer than one large-scene start raises a HarvestPlanError naming it."""
    with pytest.raises(HarvestPlanError, match="race_share"):
        best.BestPlanner(race_share=1.0)
    with pytest.raises(HarvestPlanError, match="large_starts"):
        best.BestPlanner(large_starts=0)


def test_best_races_the_shortest_greedy_plans_on_large_scenes(robot: Robot) -> None:
    """Above ga_max_fruits the starts are the large_starts shortest distinct greedy plans, shortest first."""
    state = PlanningState.from_scene(robot, make_scene(robot, 12, np.random.default_rng(2), "uniform"))
    greedy = sorted({greedy_plan(state, la)[3] for la in best.BEST_LOOKAHEADS})
    for keep in (1, 3):
        starts = best.BestPlanner(ga_max_fruits=10, large_starts=keep).starts(state, np.random.default_rng(0),
                                                                              MaxIterations(3))
        assert [state.makespan(*q) for q in starts] == greedy[:keep]
    assert len(greedy) >= 3  # the scene has three distinct greedy plans, so the race has three starts
