"""Planner options: typed from key=value text and checked against the planner's parameters."""

from __future__ import annotations

import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.options import factory_options, parse_option_strings
from harvestplan.planners.registry import get_planner, planner_info


def test_options_are_typed_by_their_defaults():
    """Integers, floats, booleans and text come out typed; underscores and dashes both work."""
    known = {"k": 8, "budget_s": 2.0, "replan": True, "model": "arms", "policy": None}
    got = parse_option_strings("x", known, ["k=16", "budget-s=0.5", "replan=no", "model=beam", "policy=runs/a.json"])
    assert got == {"k": 16, "budget_s": 0.5, "replan": False, "model": "beam", "policy": "runs/a.json"}


def test_unknown_option_lists_the_planners_options():
    """An option the planner does not take is refused with the ones it does."""
    with pytest.raises(HarvestPlanError, match="has no option 'popsize'; its options: iterations, num_elite"):
        get_planner("tao-ga", popsize=3)
    with pytest.raises(HarvestPlanError, match="must be float"):
        parse_option_strings("lns", planner_info("lns").options(), ["time_limit_s=fast"])


def test_wrapped_planners_take_their_base_planners_options():
    """tao-ga-replan takes tao-ga's options; a factory with **kwargs accepts any name."""
    assert planner_info("tao-ga-replan").options() == planner_info("tao-ga").options()
    assert get_planner("tao-ga-replan", population=10).base.params.population == 10
    assert "**" in factory_options(lambda **kw: None)
