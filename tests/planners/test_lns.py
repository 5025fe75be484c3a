"""The local search's evaluation from snapshots, adaptive move weights and best's starts (planners/lns.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners import lns
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.lns import LNSParams, improve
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
                                 {"adapt_floor": 0.0}, {"descent_patience_per_fruit": -0.1}])
def test_lns_params_reject_bad_values(bad: dict) -> None:
    """Wrong weights, decay, floor or patience raise a HarvestPlanError naming the field."""
    with pytest.raises(HarvestPlanError, match=next(iter(bad)).split("_")[0]):
        LNSParams(**bad)


def test_adapt_favours_the_kind_with_more_gain_per_evaluation() -> None:
    """The kind with the best decayed gain per evaluation gets the full weight; the others keep the floor."""
    p = LNSParams(move_weights=(1.0,) * lns.NUM_MOVES, adapt_decay=0.5, adapt_floor=0.1)
    score, stats = np.zeros((lns.NUM_MOVES, 2)), np.zeros((lns.NUM_MOVES, 2))
    stats[:, 0] = 10.0
    stats[1, 1], stats[5, 1] = 2.0, 1.0
    w = lns._adapt(p, score, stats)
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
    qf, qa, ql = lns.BestPlanner(ga_max_fruits=10).start(state, np.random.default_rng(0), MaxIterations(3))
    portfolio = lns.greedy_portfolio(state, lns.BEST_LOOKAHEADS)
    assert state.makespan(qf, qa, ql) == portfolio[3]  # the greedy portfolio's plan, no GA start
