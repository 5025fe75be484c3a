"""The population search of ``best`` (planners/population.py): valid children, exact iteration counts, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.best import BestPlanner, work_per_fruit
from harvestplan.planners.greedy import greedy_starts
from harvestplan.planners.population import Phase, PopulationParams, crossover
from harvestplan.planners.state import PlanningState
from harvestplan.planners.stop import (
    MaxEvaluations,
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    NoImprovement,
    StoppingCriterion,
)
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene

ROBOT = paper_robot()


def _state(family: str, n: int, seed: int) -> PlanningState:
    return PlanningState.from_scene(ROBOT, make_scene(ROBOT, n, np.random.default_rng(seed), family))


@pytest.mark.parametrize("family", ["uniform", "clumps", "overlap"])
def test_crossover_plans_every_fruit_once_with_a_reaching_arm_of_its_group(family: str) -> None:
    """A child holds each open fruit exactly once, each with an arm of its queue's group that reaches it."""
    state = _state(family, 30, 7)
    starts = greedy_starts(state, (6, 3, 0, 2), None, 4)
    rng = np.random.default_rng(0)
    for k in range(20):
        a, b = starts[k % len(starts)][:3], starts[(k + 1) % len(starts)][:3]
        qf, qa, ql = crossover(state, a, b, rng)
        picked = [int(qf[g, i]) for g in range(len(ql)) for i in range(ql[g])]
        assert sorted(picked) == sorted(int(f) for f in state.open_fruits())
        for g in range(len(ql)):
            for i in range(ql[g]):
                arm = int(qa[g, i])
                assert state.arm_group[arm] == g and state.reach[qf[g, i], arm]


def test_population_counts_exactly_the_stops_iterations_and_is_deterministic() -> None:
    """Under MaxIterations(n) the search makes n batches of moves; the same seed gives the same simulated plan."""
    state = _state("overlap", 25, 3)
    planner = BestPlanner(population=4, population_start_iters=10, population_child_iters=5)
    runs = [planner.plan_state(state, np.random.default_rng(1), MaxIterations(60)) for _ in range(2)]
    (plan, info), (plan2, info2) = runs
    assert info["moves"] == 60 * planner.params.batch
    assert plan.queues == plan2.queues and info["predicted_makespan_s"] == info2["predicted_makespan_s"]
    assert state.makespan(*plan.to_arrays()) == info["predicted_makespan_s"]
    assert info["predicted_makespan_s"] <= info["start_makespan_s"]


def test_a_phase_does_not_charge_its_own_last_check_to_the_parent() -> None:
    """Phase(parent, k) passes k checks on; the check that ends it on its count is not passed on."""
    parent = MaxIterations(10)
    phase = Phase(parent, 3)
    assert [phase(1.0) for _ in range(4)] == [False, False, False, True]
    assert parent.calls == 3 and not phase.parent_stopped


def test_bad_population_options_are_refused() -> None:
    """A population of one, or education of zero iterations, is refused with a message."""
    with pytest.raises(HarvestPlanError, match="population size"):
        PopulationParams(size=1)
    with pytest.raises(HarvestPlanError, match="population size"):
        BestPlanner(population=4, population_child_iters=0)


def test_best_switches_to_the_population_above_its_work_per_fruit() -> None:
    """best's default runs the population search (size 8) above ga_max_fruits where the stop allows enough work."""
    state = _state("uniform", 25, 4)  # 25 open fruits: 60 iterations are 2.4 a fruit, 40 are 1.6
    educate = {"population_start_iters": 10, "population_child_iters": 5}
    auto = BestPlanner(population_above=2.0, ga_max_fruits=20, **educate)
    always = BestPlanner(population=8, ga_max_fruits=20, **educate)
    race = BestPlanner(population_above=0.0, ga_max_fruits=20)

    def run(planner: BestPlanner, stop: StoppingCriterion) -> tuple[float, int]:
        info = planner.plan_state(state, np.random.default_rng(3), stop)[1]
        return info["predicted_makespan_s"], info["moves"]

    assert auto.population_for(state, MaxIterations(60)) == PopulationParams(8, 10, 5)
    assert run(auto, MaxIterations(60)) == run(always, MaxIterations(60))
    assert run(auto, MaxEvaluations(6000)) == run(always, MaxEvaluations(6000))
    assert auto.population_for(state, MaxIterations(40)) is None
    assert run(auto, MaxIterations(40)) == run(race, MaxIterations(40))
    assert auto.population_for(state, MultipleCriteria([MaxIterations(60), MaxRuntime(60.0)])) is None
    assert BestPlanner(population_above=2.0).population_for(state, MaxIterations(60)) is None  # 25 <= 60 fruits


def test_work_per_fruit_counts_iterations_and_evaluations_but_not_the_clock() -> None:
    """Iterations per fruit from the tightest counted term; an evaluation is 1/batch iteration; a runtime term: None."""
    assert work_per_fruit(MaxIterations(500), 100, 10) == 50.0
    assert work_per_fruit(MultipleCriteria([MaxIterations(500), MaxEvaluations(20000)]), 100, 10) == 20.0
    assert work_per_fruit(MaxRuntime(4.0), 100, 10) is None
    assert work_per_fruit(NoImprovement(5), 100, 10) is None
    with pytest.raises(HarvestPlanError, match="population_above"):
        BestPlanner(population_above=-1.0)
