"""The stopping rules and the ``--stop`` grammar."""

from __future__ import annotations

import math

import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.stop import (
    MaxEvaluations,
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    NoImprovement,
    StoppingCriterion,
    fresh,
    is_deterministic,
    parse_stop,
    time_left_s,
)


def _calls_until_stop(rule: StoppingCriterion, costs, evaluations: int = 1) -> int:
    for k, c in enumerate(costs):
        if rule(c, evaluations):
            return k
    return -1


def test_max_iterations_allows_exactly_n():
    """MaxIterations(n) lets n iterations run: the (n+1)-th call stops."""
    assert _calls_until_stop(MaxIterations(3), [1.0] * 10) == 3
    assert MaxIterations(0)(1.0)


def test_max_evaluations_counts_what_it_is_told():
    """MaxEvaluations sums the evaluations reported since each previous call."""
    rule = MaxEvaluations(100)
    assert not rule(1.0, 60) and rule(1.0, 40)


def test_no_improvement_resets_on_better_cost():
    """NoImprovement(2) stops after 2 calls without a better cost; an improvement restarts the count."""
    assert _calls_until_stop(NoImprovement(2), [5.0, 4.0, 4.0, 3.0, 3.0, 3.0, 3.0]) == 6


def test_max_runtime_zero_stops_at_once_and_reports_time_left():
    """MaxRuntime(0) stops at the first call; an unstarted rule has its whole limit left."""
    assert MaxRuntime(0.0)(1.0)
    assert time_left_s(MaxRuntime(7.0)) == 7.0
    assert time_left_s(MaxIterations(3)) is None


def test_multiple_criteria_calls_every_rule():
    """MultipleCriteria stops at the first rule met, and every rule keeps counting."""
    a, b = MaxIterations(5), MaxEvaluations(30)
    rule = MultipleCriteria([a, b])
    assert _calls_until_stop(rule, [1.0] * 10, evaluations=10) == 2  # 10 + 10 + 10 >= 30
    assert a._calls == 3


def test_fresh_copies_are_independent():
    """A fresh copy of a rule starts counting from zero."""
    rule = MaxIterations(1)
    copy = fresh(rule)
    rule(1.0)
    assert not copy(1.0) and rule(1.0)


@pytest.mark.parametrize("text, expected", [
    ("iterations=2000", "MaxIterations(2000)"),
    ("evaluations=1e5", "MaxEvaluations(100000)"),
    ("runtime=2.5s", "MaxRuntime(2.5)"),
    ("no-improvement=50", "NoImprovement(50)"),
    ("iterations=10, runtime=30", "MultipleCriteria([MaxIterations(10), MaxRuntime(30)])"),
])
def test_parse_stop_grammar(text, expected):
    """Each --stop term maps to its rule; several terms combine into MultipleCriteria."""
    assert repr(parse_stop(text)) == expected


@pytest.mark.parametrize("text", ["iterations=inf", "runtime=nan", "runtime=-1", "evaluations=-5", "iterations=2.5",
                                  "iterations", "speed=3", "runtime=fast", ""])
def test_parse_stop_refuses_bad_values(text):
    """Infinite, NaN, negative, fractional counts and unknown keys are refused with a HarvestPlanError."""
    with pytest.raises(HarvestPlanError) as err:
        parse_stop(text)
    assert "--stop" in str(err.value)


def test_rules_validate_their_arguments():
    """The rule classes refuse bad limits too (the API, not only the CLI)."""
    for bad in (lambda: MaxIterations(-1), lambda: MaxRuntime(math.inf), lambda: MaxEvaluations(1.5),
                lambda: NoImprovement(-2), lambda: MultipleCriteria([])):
        with pytest.raises(HarvestPlanError):
            bad()


def test_is_deterministic():
    """Only rules without a runtime term are deterministic."""
    assert is_deterministic(parse_stop("iterations=5,no-improvement=3"))
    assert not is_deterministic(parse_stop("iterations=5,runtime=3"))


def test_share_takes_a_fraction_of_what_the_parent_has_left_and_counts_in_it() -> None:
    """A Share of an evaluation budget stops at its fraction, and the parent counts the phase's evaluations."""
    from harvestplan.planners.stop import Share, evaluations_left, iterations_left

    parent = MultipleCriteria([MaxEvaluations(100), MaxIterations(40)])
    part = Share(parent, 0.25)
    assert part.counted and _calls_until_stop(part, [1.0] * 100, evaluations=5) == 4  # the 5th call reaches ceil(0.25 * 100) = 25
    assert evaluations_left(parent) == 75 and iterations_left(parent) == 35
    rest = Share(parent, 1.0)
    assert _calls_until_stop(rest, [1.0] * 100, evaluations=5) == 14  # the parent's 100 evaluations end it
    assert not Share(NoImprovement(3), 0.5).counted
    with pytest.raises(HarvestPlanError, match="share"):
        Share(parent, 0.0)
