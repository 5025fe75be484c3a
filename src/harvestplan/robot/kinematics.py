"""The time model of one Cartesian axis: the paper's eq. 1-4, with eq. 3 corrected.

Every axis follows a trapezoidal velocity profile with maximum speed ``v`` and maximum
acceleration ``a``. The acceleration (and deceleration) distance is ``s = v**2 / (2 a)``
(eq. 2). A move of distance ``d`` lasts

* ``2 * sqrt(d / a)`` when ``d <= 2 s`` (triangular profile, top speed never reached), and
* ``v / a + d / v`` otherwise (trapezoidal profile).

The paper's eq. 3 writes the second branch as ``v/a + (d - 2s)/v``; that is discontinuous at
``d = 2s`` and undercounts the cruise time by ``2s/v`` (see docs/model.md). The form above is
the physically correct one: continuous, non-decreasing in ``d``, and ``t(0) = 0``.

A multi-axis transition lasts the longest of its axes (eq. 4).

These functions are compiled with numba so the simulator kernel (`harvestplan.sim.core`)
calls them from its hot loop; they are the only implementation of the time model in the
package.
"""

from __future__ import annotations

import math

from harvestplan.util.jit import njit


@njit(cache=True)
def axis_time(dist_m: float, v_max: float, a_max: float) -> float:
    """Duration of a rest-to-rest move of one axis (corrected eq. 3).

    Args:
        dist_m: Distance to travel (absolute value is used), in metres.
        v_max: Maximum speed of the axis, m/s (> 0).
        a_max: Maximum acceleration of the axis, m/s^2 (> 0).

    Returns:
        The move's duration in seconds.
    """
    d = abs(dist_m)
    if d <= 0.0:
        return 0.0
    s = v_max * v_max / (2.0 * a_max)
    if d <= 2.0 * s:
        return 2.0 * math.sqrt(d / a_max)
    return v_max / a_max + d / v_max


@njit(cache=True)
def axis_progress(dist_m: float, v_max: float, a_max: float, tau_s: float) -> float:
    """Distance covered ``tau_s`` seconds into a rest-to-rest move of ``dist_m`` (>= 0).

    This is the position along the same trapezoidal profile :func:`axis_time` times; the
    trace uses it to sample trajectories (safety checks, Fig. 6 paths, animations).
    """
    d = abs(dist_m)
    if d <= 0.0 or tau_s <= 0.0:
        return 0.0
    total = axis_time(d, v_max, a_max)
    if tau_s >= total:
        return d
    s = v_max * v_max / (2.0 * a_max)
    if d <= 2.0 * s:
        half = total / 2.0
        if tau_s <= half:
            return 0.5 * a_max * tau_s * tau_s
        rem = total - tau_s
        return d - 0.5 * a_max * rem * rem
    t_acc = v_max / a_max
    if tau_s <= t_acc:
        return 0.5 * a_max * tau_s * tau_s
    if tau_s <= total - t_acc:
        return s + v_max * (tau_s - t_acc)
    rem = total - tau_s
    return d - 0.5 * a_max * rem * rem


@njit(cache=True)
def transition_time(
    dx_m: float, dy_m: float, dz_m: float,
    vx: float, vy: float, vz: float,
    ax: float, ay: float, az: float,
) -> float:
    """Duration of a transition that moves the three axes at once (eq. 4): the slowest axis."""
    tx = axis_time(dx_m, vx, ax)
    ty = axis_time(dy_m, vy, ay)
    tz = axis_time(dz_m, vz, az)
    return max(tx, max(ty, tz))
