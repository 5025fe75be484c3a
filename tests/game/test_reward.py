"""The reward's configuration and its time split."""

from __future__ import annotations

import pytest

from harvestplan.errors import ConfigError
from harvestplan.game import RewardConfig, step_reward
from harvestplan.game.reward import split_makespan_increase
from harvestplan.sim.simulator import StepOutcome


def _outcome(**kw) -> StepOutcome:
    base = dict(passed=False, group=0, arm_id=0, fruit_id=0, decided_s=0.0, start_s=2.0, grasp_end_s=10.0,
                place_end_s=15.0, wait_s=2.0, wait_cause="other_group_aeg", new_fruit=True)
    base.update(kw)
    return StepOutcome(**base)


def test_split_charges_only_new_clock_time():
    """Makespan growth from 8 s to 15 s is 2 s of AEG and 5 s of RP."""
    assert split_makespan_increase(8.0, 15.0, _outcome()) == pytest.approx((2.0, 5.0, 0.0))
    assert split_makespan_increase(20.0, 20.0, _outcome()) == (0.0, 0.0, 0.0)


def test_step_reward_terms():
    """Time, exploration and conflict terms follow the configured rates."""
    r, terms = step_reward(RewardConfig(), _outcome(), 0.0, 15.0, harvested=False, truncated=False)
    assert terms["r_time_aeg"] == pytest.approx(-0.8) and terms["r_time_rp"] == pytest.approx(-0.5)
    assert terms["r_time_idle"] == pytest.approx(-0.2)
    assert terms["r_exploration"] == 0.05 and terms["r_conflict"] == pytest.approx(-0.1)
    assert r == pytest.approx(-1.5 + 0.05 - 0.1)


def test_terminal_terms_add_or_replace():
    """+100 is added to the step reward, or replaces it in the literal reading of eq. 7."""
    r, _ = step_reward(RewardConfig(), _outcome(), 0.0, 15.0, harvested=True, truncated=False)
    assert r == pytest.approx(100.0 - 1.55)
    r, _ = step_reward(RewardConfig(terminal_replaces_step=True), _outcome(), 0.0, 15.0, harvested=True,
                       truncated=False)
    assert r == 100.0
    r, terms = step_reward(RewardConfig(), None, 0.0, 0.0, harvested=False, truncated=True)
    assert r == -50.0 and terms["r_pass"] == 0.0


def test_config_validation_and_from_dict():
    """Bad coefficients and unknown keys are ConfigErrors; from_dict builds the rest."""
    with pytest.raises(ConfigError, match="aeg_per_s"):
        RewardConfig(aeg_per_s=-1.0)
    with pytest.raises(ConfigError, match="wait causes"):
        RewardConfig(conflict_causes=("nope",))
    with pytest.raises(ConfigError, match="unknown reward keys"):
        RewardConfig.from_dict({"time_scale": 1.0})
    assert RewardConfig.from_dict({"exploration": 0.0}).exploration == 0.0
