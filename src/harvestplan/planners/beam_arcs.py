"""Least beam gaps between consecutive picks of one group, with the arms' beam sharing (docs/lower_bound.md).

For two consecutive picks ``i -> j`` of group ``g`` (``i`` by arm ``a``, ``j`` by arm ``b``),
the gap from ``i``'s grasp end to ``j``'s extension start is at least

* ``t_z(|z_i - z_j|)`` (the beam's legs, v1 item 4), and
* when ``b == a``: ``E_i + t_place + max(t_x(|x_i - x_j|), uz)`` (the arm retracts and places
  before it approaches; nothing pushes it in between);
* when ``b != a`` and ``a`` stands in ``b``'s way (``k = |b - a|`` arms apart, ``b`` right of
  ``a`` and ``x_j - x_i < k d_x``, or left of it and ``x_i - x_j < k d_x``): ``E_i +
  max(t_x(x_i + k d_x - x_j), uz)`` (or ``t_x(x_j + k d_x - x_i)``): ``b`` waits for ``a``'s
  retraction and moves at least that far.

``uz`` is ``t_z(|z_i - z_j|)`` when the beam moves against the only direction other beams can
push it in, else 0. :func:`beam_arc_costs` takes the least over the arm pairs that reach the
two fruits. :func:`assignment_load_bound` is the load bound whose setups form an assignment
(each pick has one predecessor, each pick or group start precedes at most one pick).
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.util.jit import njit

X_EPS_M = 1e-6  # pairs closer than this to the conflict threshold are left out (float safety)


@njit(cache=True)
def pair_gap_s(xi: float, zi: float, xj: float, zj: float, e_i: float, t_place: float, k: int, right: bool,
               up: bool, down: bool, dx: float, vx: float, ax: float, vz: float, az: float) -> float:
    """Least gap for ``i`` (arm ``a``) then ``j`` (arm ``b``, ``k`` arms apart; ``right``: ``b`` right of ``a``)."""
    tz = axis_time(zj - zi, vz, az)
    dz = zj - zi
    uz = tz
    if up and down:
        uz = 0.0
    elif up and dz > 0.0:  # pushed only upwards: an upward move may be shortened
        uz = 0.0
    elif down and dz < 0.0:
        uz = 0.0
    if k == 0:
        return max(tz, e_i + t_place + max(axis_time(xj - xi, vx, ax), uz))
    if right:
        need = xi + k * dx - xj
    else:
        need = xj + k * dx - xi
    if need > X_EPS_M:
        return max(tz, e_i + max(axis_time(need, vx, ax), uz))
    return tz


@njit(cache=True)
def beam_arc_costs(pos: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, ext: np.ndarray, t_place: float,
                   dx: float, vx: float, ax: float, vz: float, az: float) -> np.ndarray:
    """``cost [G, m, m]``: least gap from ``i``'s grasp end to ``j``'s extension start on beam ``g``.

    ``pos [m, 3]``, ``reach [m, A]``, ``ext [m]`` (extension times); ``inf`` where ``g`` does not
    reach both fruits and on the diagonal. Top beam (0) is pushed only up, the bottom one only
    down (module docstring).
    """
    num_groups, m = grp_off.shape[0] - 1, pos.shape[0]
    cost = np.full((num_groups, m, m), np.inf)
    for g in range(num_groups):
        up, down = g < num_groups - 1, g > 0
        for i in range(m):
            for j in range(m):
                if i == j:
                    continue
                best = np.inf
                for a in range(grp_off[g], grp_off[g + 1]):
                    if not reach[i, a]:
                        continue
                    for b in range(grp_off[g], grp_off[g + 1]):
                        if reach[j, b]:
                            c = pair_gap_s(pos[i, 0], pos[i, 2], pos[j, 0], pos[j, 2], ext[i], t_place, abs(b - a),
                                           b > a, up, down, dx, vx, ax, vz, az)
                            best = min(best, c)
                cost[g, i, j] = best
    return cost


def incoming_setups(cost: np.ndarray, groups: tuple[np.ndarray, ...]) -> np.ndarray:
    """``[G, m]``: each pick's cheapest gap from another pick of its group (0 when it has none; inf: not reached)."""
    out = np.full(cost.shape[:2], np.inf)
    for g, idx in enumerate(groups):
        if len(idx):
            least = cost[g][:, idx].min(axis=0)
            out[g, idx] = np.where(np.isfinite(least), least, 0.0)
    return out


def assignment_load_bound(cost: np.ndarray, first: np.ndarray, dur: np.ndarray, groups: tuple[np.ndarray, ...],
                          release_min_s: float, tail_min_s: float) -> float:
    """Load bound whose setups form an assignment (one predecessor per pick, one successor at most).

    ``cost [G, m, m]`` from :func:`beam_arc_costs`, ``first [G, m]`` the least setup of a group's
    first pick, ``dur [m]`` extend + grasp. In every run the picks of each group form a chain
    from the group's start, so ``sum_g (busy time of g) >= min over assignments of
    sum_j (dur_j + setup into j)``, the predecessor of ``j`` being another pick that a group
    reaching both could have made just before, or a group's start (each used at most once);
    averaged over the groups, plus the earliest release and the shortest tail. Solved with
    :func:`harvestplan.planners.assignment.min_cost_assignment` (the Hungarian method; the
    same on every install); 0 when no assignment exists.
    """
    from harvestplan.planners.assignment import min_cost_assignment

    num_groups, m = cost.shape[0], cost.shape[1]
    if m == 0:
        return 0.0
    big = 1e9
    # rows: fruits (successors); columns: fruits (predecessors), then the group starts
    arc = cost.min(axis=0).T  # [successor j, predecessor i]
    mat = np.full((m, m + num_groups), big)
    mat[:, :m] = np.where(np.isfinite(arc), arc, big)
    for g in range(num_groups):
        idx = groups[g]
        mat[idx, m + g] = first[g, idx]
    mat += dur[:, None]
    rows, cols = min_cost_assignment(mat)
    value = float(mat[rows, cols].sum())
    if value >= big:
        return 0.0
    return value / num_groups + release_min_s + tail_min_s


def beam_hops(pos: np.ndarray, reach: np.ndarray, robot: Robot) -> np.ndarray:
    """``hop [G, n]``: each fruit's least beam gap from another fruit of the group (the exact planner's node bound).

    ``pos [n, 3]`` and ``reach [n, A]`` of the whole scene (a superset of what is left, so
    the value stays a lower bound at every node); 0 where the group reaches no other fruit,
    inf where it does not reach the fruit.
    """
    grp_off = np.asarray(robot.group_arm_offsets, dtype=np.int64)
    ext = np.array([axis_time(float(y), robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2) for y in pos[:, 1]])
    cost = beam_arc_costs(np.ascontiguousarray(pos, dtype=np.float64), np.ascontiguousarray(reach), grp_off, ext,
                          float(robot.t_place_s), float(robot.d_x_m), robot.axis_x.v_max_mps, robot.axis_x.a_max_mps2,
                          robot.axis_z.v_max_mps, robot.axis_z.a_max_mps2)
    groups = tuple(np.flatnonzero(reach[:, grp_off[g]:grp_off[g + 1]].any(axis=1)) for g in range(robot.num_groups))
    return incoming_setups(cost, groups)
