"""The time model of one axis: the paper's eq. 1-4 with eq. 3 corrected (MODEL.md sec. 2)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.robot.io import paper_robot
from harvestplan.robot.kinematics import axis_progress, axis_time, transition_time

speeds = st.floats(0.01, 5.0)
accels = st.floats(0.05, 10.0)
dists = st.floats(0.0, 5.0)


def test_zero_distance_takes_no_time() -> None:
    """t(0) = 0 for any speed and acceleration."""
    for v, a in ((0.25, 1.0), (0.1, 0.3), (3.0, 9.0)):
        assert axis_time(0.0, v, a) == 0.0


def test_table1_values_by_hand() -> None:
    """Hand-worked values with Table 1 speeds and a = 1 m/s^2 on both branches of eq. 3."""
    # x: v = 0.25, s = 0.03125, 2s = 0.0625. d = 0.04 -> triangle 2 sqrt(0.04) = 0.4 s
    assert math.isclose(axis_time(0.04, 0.25, 1.0), 0.4, abs_tol=1e-12)
    # d = 0.5 -> trapezoid v/a + d/v = 0.25 + 2.0 = 2.25 s
    assert math.isclose(axis_time(0.5, 0.25, 1.0), 2.25, abs_tol=1e-12)
    # y: v = 0.1, d = 0.2 -> 0.1 + 2.0 = 2.1 s; z: v = 0.3, d = 0.5 -> 0.3 + 5/3 s
    assert math.isclose(axis_time(0.2, 0.1, 1.0), 2.1, abs_tol=1e-12)
    assert math.isclose(axis_time(0.5, 0.3, 1.0), 0.3 + 0.5 / 0.3, abs_tol=1e-12)


@settings(max_examples=300, deadline=None)
@given(v=speeds, a=accels)
def test_continuous_at_two_s(v: float, a: float) -> None:
    """Both branches meet at d = 2s (both give 2v/a), and t is continuous across it."""
    two_s = v * v / a
    assert math.isclose(axis_time(two_s, v, a), 2.0 * v / a, rel_tol=1e-12)
    eps = 1e-9 * max(two_s, 1e-3)
    below, above = axis_time(two_s - eps, v, a), axis_time(two_s + eps, v, a)
    assert abs(above - below) <= 1e-6 * max(1.0, 2.0 * v / a)


def test_paper_eq3_as_printed_is_discontinuous() -> None:
    """The paper's second branch v/a + (d - 2s)/v jumps by 2s/v at d = 2s; ours does not."""
    v, a = 0.25, 1.0
    two_s = v * v / a
    triangle = 2.0 * math.sqrt(two_s / a)
    paper = v / a + (two_s - two_s) / v
    assert math.isclose(triangle - paper, two_s / v, rel_tol=1e-12)
    assert math.isclose(axis_time(two_s * 1.000001, v, a), triangle, rel_tol=1e-5)


@settings(max_examples=500, deadline=None)
@given(d1=dists, d2=dists, v=speeds, a=accels)
def test_non_decreasing_in_distance(d1: float, d2: float, v: float, a: float) -> None:
    """A longer move never takes less time."""
    lo, hi = min(d1, d2), max(d1, d2)
    assert axis_time(lo, v, a) <= axis_time(hi, v, a) + 1e-12


@settings(max_examples=200, deadline=None)
@given(d=dists, v=speeds, a=accels)
def test_sign_does_not_matter(d: float, v: float, a: float) -> None:
    """Moving back takes as long as moving forward."""
    assert axis_time(-d, v, a) == axis_time(d, v, a)


@settings(max_examples=200, deadline=None)
@given(d=st.floats(1e-4, 3.0), v=speeds, a=accels)
def test_progress_consistent_with_time(d: float, v: float, a: float) -> None:
    """axis_progress runs 0 -> d over exactly axis_time, monotone, symmetric, within v and a."""
    total = axis_time(d, v, a)
    assert axis_progress(d, v, a, 0.0) == 0.0
    assert axis_progress(d, v, a, total) == d
    assert axis_progress(d, v, a, total + 1.0) == d
    taus = np.linspace(0.0, total, 401)
    p = np.array([axis_progress(d, v, a, t) for t in taus])
    assert np.all(np.diff(p) >= -1e-12)
    dt = taus[1] - taus[0]
    assert np.max(np.diff(p)) <= v * dt * (1 + 1e-9) + 1e-12  # never faster than v
    back = np.array([d - axis_progress(d, v, a, total - t) for t in taus])
    assert np.allclose(p, back, atol=1e-9 * max(1.0, d))  # the profile is symmetric
    # each partial distance is first reached no earlier than a rest-to-rest move of it could
    for x_frac in (0.1, 0.5, 0.9):
        x = x_frac * d
        reached = taus[np.argmax(p >= x - 1e-12)]
        assert reached >= 0.5 * axis_time(x, v, a) - dt - 1e-9


@settings(max_examples=200, deadline=None)
@given(dx=dists, dy=dists, dz=dists)
def test_transition_is_slowest_axis(dx: float, dy: float, dz: float) -> None:
    """Eq. 4: a simultaneous multi-axis move lasts as long as its slowest axis."""
    r = paper_robot()
    vx, vy, vz = r.axis_x.v_max_mps, r.axis_y.v_max_mps, r.axis_z.v_max_mps
    t = transition_time(dx, dy, dz, vx, vy, vz, 1.0, 1.0, 1.0)
    assert t == max(axis_time(dx, vx, 1.0), axis_time(dy, vy, 1.0), axis_time(dz, vz, 1.0))


def test_pick_time_eq5_by_hand() -> None:
    """Eq. 5 from (0.5, 1.4) to fruit (0.3, 0.2, 1.7): 1.3 + 2.1 + 3 + 2.1 + 2 = 10.5 s."""
    # approach (eq. 4): x 0.2 m -> v/a + d/v = 0.25 + 0.8 = 1.05 s; z 0.3 m -> 0.3 + 1.0 = 1.3 s;
    # max = 1.3 s. Extension and retraction 0.2 m -> 0.1 + 2.0 = 2.1 s each.
    r = paper_robot()
    t = r.pick_time_s(0.5, 1.4, np.array([0.3, 0.2, 1.7]))
    assert math.isclose(t, 1.3 + 2.1 + 3.0 + 2.1 + 2.0, abs_tol=1e-12)
