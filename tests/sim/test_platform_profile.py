"""A platform speed that varies along the row (continuous motion with a speed profile)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from harvestplan.errors import InvalidDecisionError
from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.platform_profile import SpeedProfile, intercept_profile_s, plat_dx
from harvestplan.sim.state import RP_VPLAT
from harvestplan.sim.tracking import intercept_s

VX, AX = 0.25, 1.0
PROFILE = SpeedProfile.from_pace(np.array([0.0, 0.3, 0.6, 0.9, 1.2]), np.array([0.004, 0.012, 0.002, 0.008]))


def _rp(profile: SpeedProfile) -> tuple[np.ndarray, int]:
    """A parameter vector of a robot with no arms, carrying ``profile`` (the layout of sim/platform_profile.py)."""
    return np.array([0.0] * RP_VPLAT + [profile.max_speed_mps] + profile.params()), RP_VPLAT + 1


def test_profile_is_checked():
    """Times must start at 0 and increase, speeds must be positive, as many of each."""
    for t, v in (((0.0, 0.0), (0.1, 0.1)), ((1.0,), (0.1,)), ((0.0,), (0.0,)), ((0.0, 1.0), (0.1,))):
        with pytest.raises(InvalidDecisionError, match="speed profile"):
            SpeedProfile(t, v)


def test_travel_and_its_inverse_agree():
    """Travel is piecewise linear through the segment edges, and time_at_s inverts it (also past the last edge)."""
    assert np.allclose(PROFILE.positions_m, [0.0, 0.3, 0.6, 0.9])
    assert np.allclose(PROFILE.start_s, [0.0, 75.0, 100.0, 250.0])
    x = np.array([-0.1, 0.0, 0.1, 0.3, 0.45, 0.95, 3.0])
    assert np.allclose(PROFILE.travel_m(PROFILE.time_at_s(x)), x)
    assert PROFILE.travel_m(500.0) == pytest.approx(0.9 + 250.0 * 0.008)


@given(st.floats(-1.2, 1.2), st.floats(0.0, 600.0), st.floats(0.0, 5.0))
@settings(max_examples=200, deadline=None)
def test_intercept_under_a_profile_is_feasible(gap, t0, t_min):
    """The arm reaches the fruit's future position in time, wherever the approach starts on the profile."""
    rp, base = _rp(PROFILE)
    T = intercept_profile_s(rp, base, gap, t0, t_min, VX, AX)
    assert T >= t_min
    assert axis_time(gap - plat_dx(rp, base, t0, T), VX, AX) <= T + 1e-9


@given(st.floats(-1.2, 1.2), st.floats(0.001, 0.2), st.floats(0.0, 5.0))
@example(1.571519452163335e-86, 0.003, 0.0)  # a gap below one ulp of the clock (found by hypothesis)
@settings(max_examples=200, deadline=None)
def test_one_speed_profile_intercepts_as_the_constant_speed(gap, v, t_min):
    """A profile of one speed gives the constant-speed intercept (to bisection precision)."""
    rp, base = _rp(SpeedProfile((0.0,), (v,)))
    assert intercept_profile_s(rp, base, gap, 3.0, t_min, VX, AX) == pytest.approx(intercept_s(gap, v, t_min, VX, AX),
                                                                                   abs=1e-9)
