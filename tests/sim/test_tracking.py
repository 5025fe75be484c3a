"""The intercept of a moving fruit (continuous platform motion)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.tracking import intercept_s

VX, AX = 0.25, 1.0


@given(st.floats(-1.2, 1.2), st.floats(0.0, 5.0))
@settings(max_examples=200, deadline=None)
def test_stationary_limit_is_eq4(gap, t_min):
    """With v = 0 the approach lasts max(t_x, t_min), the stationary eq. 4."""
    assert intercept_s(gap, 0.0, t_min, VX, AX) == max(axis_time(gap, VX, AX), t_min)


@given(st.floats(-1.2, 1.2), st.floats(0.001, 0.2), st.floats(0.0, 5.0))
@settings(max_examples=300, deadline=None)
def test_intercept_is_feasible_and_tight(gap, v, t_min):
    """The arm reaches the fruit's future position in time, and a slightly shorter approach would not."""
    T = intercept_s(gap, v, t_min, VX, AX)
    assert T >= t_min
    assert axis_time(gap - v * T, VX, AX) <= T + 1e-9
    if T > t_min + 1e-6:
        shorter = T - 1e-6
        assert axis_time(gap - v * shorter, VX, AX) > shorter - 1e-9 or gap - v * shorter < 0


def test_approaching_fruit_is_met_sooner_than_a_receding_one():
    """A fruit sliding toward the arm is met sooner than one sliding away at the same distance."""
    toward = intercept_s(0.5, 0.1, 0.0, VX, AX)
    away = intercept_s(-0.5, 0.1, 0.0, VX, AX)
    still = intercept_s(0.5, 0.0, 0.0, VX, AX)
    assert toward < still < away
