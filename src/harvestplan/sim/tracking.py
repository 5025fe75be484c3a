"""Intercepting a fruit that moves through the workspace (continuous platform motion).

When the platform drives along the row at a constant speed ``v``, the robot's base frame
moves with it, so in that frame every fruit slides toward smaller x at ``-v``. An arm picks
a moving fruit in three steps (docs/model.md, "continuous motion"):

1. **Intercept.** The approach is the stationary one (eq. 3-5): x and the beam's z move rest
   to rest, starting together. The arm's x target is where the fruit *will be* when the
   approach ends; the approach lasts the smallest ``T >= t_min`` (``t_min``: the beam's z
   move, or the time the fruit needs to enter the arm's reach) for which
   ``axis_time(|gap - v T|) <= T``; the arm reaches the point no later than the fruit and
   waits there at rest, as in the stationary model an arm whose x move is shorter than its
   beam's waits for the beam.
2. **Track.** During extension and grasp the arm's x moves at ``-v`` (the gripper stays still
   relative to the tree; the speed matching, ``v / a`` of a second, is neglected).
3. **Retract and place** at rest in the platform frame (the fruit is off the tree).

With ``v = 0`` the approach lasts ``max(t_x, t_z)``: the stationary model exactly.
"""

from __future__ import annotations

from harvestplan.robot.kinematics import axis_time
from harvestplan.util.jit import njit

BISECTIONS = 60


@njit(cache=True)
def _slack(gap_m: float, v_mps: float, dur_s: float, vx: float, ax: float) -> float:
    """``axis_time(|gap - v T|) - T``: <= 0 when an approach of ``T`` reaches the fruit in time."""
    return axis_time(gap_m - v_mps * dur_s, vx, ax) - dur_s


@njit(cache=True)
def intercept_s(gap_m: float, v_mps: float, t_min_s: float, vx: float, ax: float) -> float:
    """Duration of the approach that meets a fruit moving at ``-v`` (see the module docstring).

    Args:
        gap_m: Fruit x minus the arm's x at the approach start (platform frame), metres.
        v_mps: Platform speed ``v`` (0 <= v < vx): the fruit's x moves at ``-v``.
        t_min_s: The approach lasts at least this long (beam z move, fruit entering reach).
        vx, ax: The arm's x-axis speed and acceleration limits.

    Returns:
        ``T >= t_min_s`` with ``axis_time(|gap - v T|, vx, ax) <= T``, the smallest such up to
        bisection precision (always on the feasible side).
    """
    lo = t_min_s
    if _slack(gap_m, v_mps, lo, vx, ax) <= 0.0:
        return lo
    if v_mps <= 0.0:
        return axis_time(gap_m, vx, ax)
    if gap_m - v_mps * lo > 0.0:
        hi = gap_m / v_mps  # approaching: the slack falls until the fruit reaches the arm
    else:
        e = v_mps * lo - gap_m  # receding: the arm chases; bounded by the cruise branch of eq. 3
        hi = lo + max(0.0, (vx / ax + e / vx - lo) / (1.0 - v_mps / vx))
        while _slack(gap_m, v_mps, hi, vx, ax) > 0.0:  # rounding only
            hi = hi * (1.0 + 1e-12) + 1e-12
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _slack(gap_m, v_mps, mid, vx, ax) <= 0.0:
            hi = mid
        else:
            lo = mid
    return hi
