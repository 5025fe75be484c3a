"""The other arm's rest in a 2-arm group, and the beam gap it implies (docs/lower_bound.md item 26).

In a static scene an arm moves along x only in its own approach (to its fruit's x) or pushed by
its sibling's approach, to exactly the sibling's target ``+- d_x`` when it is closer than that
(``sim/avoidance.py``). So along a group's picks with their arms the arms' rest positions follow
(:func:`pushed_rest_m`), and the approach of a pick is at least the arm's x travel from its rest:
:func:`second_order_gap_s` is item 19's gap raised by it, :func:`second_order_route_s` a route's
cost with those gaps, the arms chosen by dynamic programming (at most the group's last placement in
every run from the initial state, one attempt per fruit).
"""

from __future__ import annotations

import numpy as np

from harvestplan.planners.beam_arcs import pair_gap_s
from harvestplan.planners.cpsat_model import Relaxation
from harvestplan.robot.kinematics import axis_time


def pushed_rest_m(left: int, arm: int, x_m: float, other_m: float, d_x_m: float) -> float:
    """The other arm's rest after ``arm`` (``left``: the group's left arm) picks at ``x_m``; it rested at ``other_m``."""
    return max(other_m, x_m + d_x_m) if arm == left else min(other_m, x_m - d_x_m)


def second_order_gap_s(rel: Relaxation, g: int, i: int, j: int, a: int, b: int, rest_b: float) -> float:
    """Least gap ``G_i -> S_j`` of group ``g`` (``i`` by arm ``a``, ``j`` by ``b``) when ``b`` rests at ``rest_b`` (item 26)."""
    vx, ax, vz, az = rel.axes
    xi, zi, xj, zj = rel.pos[i, 0], rel.pos[i, 2], rel.pos[j, 0], rel.pos[j, 2]
    up, down = g < len(rel.groups) - 1, g > 0
    c1 = pair_gap_s(xi, zi, xj, zj, float(rel.ext_s[i]), rel.t_place_s, abs(b - a), b > a, up, down, rel.d_x_m, vx, ax,
                    vz, az)
    if a == b:
        return float(c1)
    tz = axis_time(zj - zi, vz, az)
    uz = 0.0 if (up and down) or (up and zj > zi) or (down and zj < zi) else tz
    need = xi + rel.d_x_m - xj if b > a else xj + rel.d_x_m - xi
    wait = float(rel.ext_s[i]) if need > 1e-6 else 0.0
    return max(float(c1), tz, wait + max(axis_time(xj - rest_b, vx, ax), uz))


def second_order_route_s(rel: Relaxation, g: int, order: list[int]) -> float:
    """Group ``g``'s route through ``order`` charged with :func:`second_order_gap_s`, the arms chosen by dynamic programming.

    2-arm groups only (else nan). A state is (arm of the last pick, the other arm's rest x): the other
    arm rests where it last picked, moved only by the pushes of this arm's picks since (exactly to
    ``x + d_x`` or ``x - d_x``, avoidance.py), so the rest positions follow from the route and its arms.
    """
    lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
    if hi - lo != 2 or not order:
        return float("nan") if order else float(rel.release_s[g])
    vx, ax, vz, az = rel.axes
    dx, x0 = rel.d_x_m, rel.arm_x0
    states: dict[tuple[int, float], float] = {}
    j = order[0]
    for a in (lo, hi - 1):
        if rel.reach[j, a]:
            other = pushed_rest_m(lo, a, float(rel.pos[j, 0]), float(x0[hi - 1] if a == lo else x0[lo]), dx)
            first = max(axis_time(rel.pos[j, 2] - rel.grp_z0[g], vz, az), axis_time(rel.pos[j, 0] - x0[a], vx, ax))
            states[a, float(other)] = float(rel.release_s[g]) + first + float(rel.dur_s[j])
    for i, j in zip(order, order[1:]):
        nxt: dict[tuple[int, float], float] = {}
        for (a, other), cost in states.items():
            for b in (lo, hi - 1):
                if not rel.reach[j, b]:
                    continue
                xj = float(rel.pos[j, 0])
                if b == a:  # the other arm is pushed away from x_j if in the way
                    key = (b, pushed_rest_m(lo, b, xj, other, dx))
                    step = second_order_gap_s(rel, g, i, j, a, b, float(rel.pos[i, 0]))
                else:  # b leaves `other`; a rests at x_i, pushed away from x_j if in the way
                    xi = float(rel.pos[i, 0])
                    key = (b, pushed_rest_m(lo, b, xj, xi, dx))
                    step = second_order_gap_s(rel, g, i, j, a, b, other)
                total = cost + step + float(rel.dur_s[j])
                nxt[key] = min(nxt.get(key, np.inf), total)
        states = nxt
    return min(states.values(), default=np.inf) + float(rel.tail_s[order[-1]])
