"""ppo-search: policy-guided anytime search; the learned planners on other robots through beam views."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.errors import ConfigError, PolicyFileError
from harvestplan.learning.features import ObservationEncoder
from harvestplan.learning.search_planner import mirror_symmetric, simulator_at
from harvestplan.planners.registry import available_planners, get_planner
from harvestplan.planners.state import PlanningState
from harvestplan.robot.description import ArmSpec, GroupSpec, Robot
from harvestplan.robot.generators import random_robot
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene, with_retries
from harvestplan.sim.simulator import Simulator


def test_registered() -> None:
    """ppo-search and its replanning version are in the registry."""
    assert {"ppo-search", "ppo-search-replan"} <= set(available_planners())


def test_search_is_deterministic_under_an_evaluation_budget_and_never_worse_than_ppo(paper) -> None:
    """With max_evaluations, the same seed gives the same plan; the plan is at least as short as ppo's."""
    scene = make_scene(paper, 14, np.random.default_rng(3), "overlap")
    p = get_planner("ppo-search", max_evaluations=300, batch=3, sample_batches=1)
    a, b = p.solve(paper, scene, seed=4), p.solve(paper, scene, seed=4)
    assert a.plan == b.plan and a.result.remaining == 0
    assert a.info["rollouts"] == 1 + 1 + 3  # greedy, greedy on the mirror, one sampled batch
    ppo = get_planner("ppo").solve(paper, scene, seed=0).result
    assert a.result.makespan_s <= ppo.makespan_s + 1e-9


def test_a_callers_iteration_stop_makes_the_whole_search_repeatable(paper) -> None:
    """With stop=MaxIterations (no max_evaluations), sampling runs a fixed number of batches too: same plan twice."""
    from harvestplan.planners.stop import MaxIterations

    scene = make_scene(paper, 14, np.random.default_rng(5), "one-side")
    p = get_planner("ppo-search", batch=3, sample_batches=2, starts=2)
    a, b = (p.solve(paper, scene, seed=1, stop=MaxIterations(3)) for _ in range(2))
    assert a.plan == b.plan and a.info["rollouts"] == 1 + 1 + 2 * 3
    assert a.info["starts"] == 1  # the caller's single stop bounds one local search


def test_several_starts_split_an_evaluation_budget(paper) -> None:
    """starts=3 polishes up to three distinct rollouts and never returns worse than the best rollout."""
    scene = make_scene(paper, 14, np.random.default_rng(6), "dense")
    r = get_planner("ppo-search", max_evaluations=300, batch=4, sample_batches=2, starts=3).solve(paper, scene, seed=2)
    assert 1 <= r.info["starts"] <= 3 and r.info["moves"] > 0
    assert r.info["predicted_makespan_s"] <= r.info["start_makespan_s"] + 1e-9


def test_a_race_between_starts_is_repeatable_and_spends_the_whole_budget(paper) -> None:
    """race_share: the starts race on part of the evaluations, the leader gets the rest; same seed, same plan."""
    scene = make_scene(paper, 14, np.random.default_rng(7), "clumps")
    p = get_planner("ppo-search", max_evaluations=800, batch=4, sample_batches=1, starts=3, race_share=0.5)
    a, b = p.solve(paper, scene, seed=3), p.solve(paper, scene, seed=3)
    assert a.plan == b.plan and a.info["starts"] == 3
    assert a.info["moves"] == 100 * (3 * 2 + 4)  # 3 starts x ceil(800 * 0.5 / 3 / 100), then 4 batches
    assert a.info["predicted_makespan_s"] <= a.info["start_makespan_s"] + 1e-9
    with pytest.raises(ConfigError, match="race_share"):
        get_planner("ppo-search", race_share=1.0)


def test_greedy_starts_join_the_rollouts_as_candidate_starts(paper) -> None:
    """greedy_starts: the shortest distinct greedy plans are starts too (the start is the best of both); repeatable."""
    from harvestplan.planners.best import BEST_LOOKAHEADS
    from harvestplan.planners.greedy import greedy_plan

    scene = make_scene(paper, 14, np.random.default_rng(9), "uniform")
    greedy = sorted({greedy_plan(PlanningState.from_scene(paper, scene), la)[3] for la in BEST_LOOKAHEADS})
    plain = get_planner("ppo-search", max_evaluations=0, sample_batches=0).solve(paper, scene, seed=0)
    both = get_planner("ppo-search", max_evaluations=0, sample_batches=0, greedy_starts=3).solve(paper, scene, seed=0)
    assert plain.info["greedy_starts"] == 0 and both.info["greedy_starts"] == min(3, len(greedy))
    assert both.info["start_makespan_s"] == pytest.approx(min(plain.info["start_makespan_s"], greedy[0]))
    p = get_planner("ppo-search", max_evaluations=600, sample_batches=0, starts=5, race_share=0.4, greedy_starts=3)
    a, b = p.solve(paper, scene, seed=1), p.solve(paper, scene, seed=1)
    assert a.plan == b.plan and 2 <= a.info["starts"] <= 5  # greedy and mirrored rollouts, up to 3 greedy plans
    with pytest.raises(ConfigError, match="greedy_starts"):
        get_planner("ppo-search", greedy_starts=-1)


def test_a_sampled_batch_that_would_overrun_the_time_share_is_not_started(paper) -> None:
    """Under a time budget far below one batch's predicted cost, only the greedy rollouts run."""
    scene = make_scene(paper, 30, np.random.default_rng(8), "uniform")
    p = get_planner("ppo-search", budget_s=0.5, batch=64, sample_share=0.2)
    p.solve(paper, scene, seed=0)  # measures the rollout time per pick
    r = p.solve(paper, scene, seed=0)
    assert r.info["rollouts"] == 2 and r.result.remaining == 0  # greedy and mirrored greedy


def test_replanning_search_leaves_nothing_in_dynamic_scenes(paper) -> None:
    """ppo-search-replan picks every fruit of a scene with retries."""
    scene = with_retries(make_scene(paper, 12, np.random.default_rng(1), "dense"), np.random.default_rng(2), 0.5)
    res = get_planner("ppo-search-replan", max_evaluations=100, sample_batches=0).solve(paper, scene, seed=0).result
    assert res.remaining == 0


def test_bad_options_are_config_errors() -> None:
    """A zero budget or a negative evaluation budget is refused with ConfigError."""
    with pytest.raises(ConfigError):
        get_planner("ppo-search", budget_s=0)
    with pytest.raises(ConfigError):
        get_planner("ppo-search", max_evaluations=-1)
    with pytest.raises(ConfigError):
        get_planner("ppo-search", starts=0)


def test_simulator_at_a_planning_state_is_that_state(paper) -> None:
    """simulator_at rebuilds the decision point a PlanningState was taken at."""
    scene = make_scene(paper, 10, np.random.default_rng(0), "uniform")
    sim = Simulator(paper, scene, record_trace=False)
    sim.decide(*np.argwhere(sim.available_mask())[0])
    back = simulator_at(PlanningState.from_simulator(sim, scene.public()))
    assert back.deciding_group == sim.deciding_group and back.now_s == sim.now_s
    assert np.array_equal(back.available_mask(), sim.available_mask())


def test_mirror_symmetry(paper) -> None:
    """The paper's robot is mirror-symmetric along x; one with a lopsided reach is not."""
    assert mirror_symmetric(paper) and mirror_symmetric(load_robot("apple12"))
    lop = Robot("lop", (GroupSpec("U", 0.0, 1.0, (ArmSpec("a", 0.0, 0.9), ArmSpec("b", 0.2, 1.2))),))
    assert not mirror_symmetric(lop)


def test_beam_views_on_apple12() -> None:
    """On a 6-beam robot, a 2-beam policy layout sees the deciding beam and its neighbour; others are padding."""
    from harvestplan.learning.features import FeatureLayout

    r = load_robot("apple12")
    enc = ObservationEncoder(r, 30, FeatureLayout(30, 2, 4, 2))
    assert list(enc.view_for(0)) == [0, 1] and list(enc.view_for(3)) == [3, 4] and list(enc.view_for(5)) == [4, 5]
    scene = make_scene(r, 30, np.random.default_rng(0), "uniform")
    sim = Simulator(r, scene, record_trace=False)
    assert sim.deciding_group == 0
    tok, _ = enc.encode_parts(sim)
    z = scene.positions_m[:, 2]
    seen_by_view = (z >= 2.0 - 1e-9)  # G1 and G2 together reach z in [2.0, 3.3]
    assert np.array_equal(tok[:30, 0] > 0.5, seen_by_view)


@pytest.mark.parametrize("seed", [0, 1])
def test_ppo_plans_for_other_robots_without_retraining(seed: int) -> None:
    """The shipped policy plans for apple12 and random 2-6 beam robots with 1-2 arms per beam: nothing left."""
    robots = [load_robot("apple12")] if seed == 0 else []
    robots.append(random_robot(np.random.default_rng(seed), max_arms=2))
    for r in robots:
        scene = make_scene(r, 16, np.random.default_rng(seed), "clumps")
        for name, kw in (("ppo", {}), ("ppo-search", {"max_evaluations": 50, "sample_batches": 0})):
            res = get_planner(name, **kw).solve(r, scene, seed=0).result
            assert res.remaining == 0 and res.picked + res.invalid == 16


def test_beams_with_more_arms_than_the_policy_name_another_planner() -> None:
    """A beam with 3 arms is outside the shipped policy: PolicyFileError naming greedy and best."""
    r = random_robot(np.random.default_rng(0), min_arms=3, max_arms=3)
    scene = make_scene(r, 8, np.random.default_rng(0), "uniform")
    with pytest.raises(PolicyFileError, match="'greedy'.*'best'"):
        get_planner("ppo").solve(r, scene, seed=0)
    with pytest.raises(PolicyFileError, match="3 arms"):
        get_planner("ppo-search").solve(r, scene, seed=0)


def test_token_limit_keeps_small_scenes_and_plans_large_ones(paper) -> None:
    """Up to n_max fruits the default token limit changes nothing; above it the plan is still complete."""
    small = make_scene(paper, 20, np.random.default_rng(2), "one-side")
    assert get_planner("ppo").solve(paper, small).plan == get_planner("ppo", max_tokens=0).solve(paper, small).plan
    big = make_scene(paper, 60, np.random.default_rng(2), "bottom-heavy")
    res = get_planner("ppo", max_tokens=16).solve(paper, big).result
    assert res.remaining == 0 and res.picked + res.invalid == 60


def test_paper_robot_view_is_the_identity(paper) -> None:
    """On the robot a layout was made for, every group is shown in its own slot and nothing is hidden."""
    from harvestplan.learning.features import FeatureLayout

    enc = ObservationEncoder(paper, 20)
    same = ObservationEncoder(paper, 20, FeatureLayout.for_robot(paper, 20))
    assert enc.identity and same.identity and list(enc.view_for(1)) == [0, 1]
    sim = Simulator(paper, make_scene(paper, 20, np.random.default_rng(1), "overlap"), record_trace=False)
    a = np.concatenate([x.ravel() for x in enc.encode_parts(sim)]).copy()
    b = np.concatenate([x.ravel() for x in same.encode_parts(sim)])
    assert np.array_equal(a, b) and enc.encode_parts(sim)[0][:20, 0].sum() == 20
