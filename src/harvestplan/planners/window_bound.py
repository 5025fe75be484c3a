"""Height windows as one machine with setups: the window setup bound (docs/lower_bound.md, item 21).

The fruits of a height window (heights spanning less than ``d_z``) are picked one at a time:
their ``[S_f, S_f + D_f]`` (extension start to grasp end) are disjoint whatever the groups
(item 14). :func:`harvestplan.planners.cpsat_model.jackson_window_bound` charges each window
its heads, work and tails, but nothing between two consecutive picks of the window. This
module charges that gap. For ``i`` then ``j`` consecutive in a window:

* **different groups** (``i`` on beam ``g``, ``j`` on beam ``h``): beam ``g`` rests at
  ``z_i`` at ``i``'s grasp end and must be at least ``|g - h| d_z`` from ``z_j``, on its own
  side (above when ``g < h``), when ``j`` extends, so it moves at least
  ``|g - h| d_z + z_j - z_i`` (``g`` above) or ``|g - h| d_z + z_i - z_j`` (``g`` below) in
  between, from rest: at least :func:`travel_from_rest_s` of that distance (item 24; the
  least over both sides, ``d_z - |z_i - z_j|``, is item 21's). On a robot of two groups beam
  ``h`` covers the same distance in one or more rest-to-rest moves that start after ``i``'s grasp
  end and end at ``j``'s extension start, unless a pick outside the window comes in between:
  at least ``min(t_z(distance), D_out)`` (:func:`rest_to_rest_s`, item 27);
* **the same group** ``g``: either ``j`` is ``g``'s next pick after ``i`` (the beam gap of
  :func:`harvestplan.planners.beam_arcs.beam_arc_costs`), or another pick ``k`` of ``g``
  lies between, outside the window (inside it, ``i`` and ``j`` would not be consecutive): at
  least ``t_z(|z_i - z_j|) + D_k`` (the beam's legs, subadditive, and ``k``'s extend + grasp).

The makespan is then at least an assignment (each pick of the window has one predecessor,
a pick or the start; each pick or the end one successor) of heads, work, gaps and tails.
"""

from __future__ import annotations

import math

import numpy as np

from harvestplan.planners.assignment import min_cost_assignment
from harvestplan.planners.cpsat_model import Relaxation
from harvestplan.robot.kinematics import axis_time

BIG_S = 1e9  # a forbidden pair in the assignment


def travel_from_rest_s(dist_m: np.ndarray, v_max: float, a_max: float) -> np.ndarray:
    """Least time to cover ``dist_m`` starting at rest, ending at any speed (``|a| <= a_max``, ``|v| <= v_max``).

    At most :func:`harvestplan.robot.kinematics.axis_time` (which also ends at rest).
    """
    d = np.maximum(np.asarray(dist_m, dtype=np.float64), 0.0)
    ramp_m = v_max * v_max / (2.0 * a_max)
    return np.where(d <= ramp_m, np.sqrt(2.0 * d / a_max), v_max / (2.0 * a_max) + d / v_max)


def rest_to_rest_s(dist_m: np.ndarray, v_max: float, a_max: float) -> np.ndarray:
    """:func:`harvestplan.robot.kinematics.axis_time` of each distance (negative ones count as 0)."""
    d = np.maximum(np.asarray(dist_m, dtype=np.float64), 0.0)
    return np.vectorize(axis_time, otypes=[np.float64])(d, v_max, a_max)


def window_gap_cases(rel: Relaxation, win: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gaps of :func:`window_gaps_s` per case of the two picks' groups.

    Returns ``(same [G, n, n], cross [G, G, n, n], member [G, n])``: ``same[g]`` when group ``g``
    makes both picks (``inf`` where ``g`` misses one), ``cross[g, h]`` when ``g != h`` makes the
    first and ``h`` the second (the side-aware distance of docs/lower_bound.md item 24; ``inf``
    on ``g == h``), ``member[g]`` which picks of the window ``g`` reaches. With two groups the
    cross gap is item 27's rest-to-rest move, capped by the least extend + grasp outside the window.
    """
    m, n, num_groups = len(rel.fruits), len(win), len(rel.groups)
    member = np.zeros((num_groups, m), dtype=bool)
    for g, idx in enumerate(rel.groups):
        member[g, idx] = True
    inside = np.zeros(m, dtype=bool)
    inside[win] = True
    z = rel.pos[win, 2]
    tz = rel.setup_s[np.ix_(win, win)]
    _vx, _ax, vz, az = rel.axes
    cross = np.full((num_groups, num_groups, n, n), np.inf)
    rise = z[None, :] - z[:, None]  # [first i, second j]: z_j - z_i
    d_out = float(rel.dur_s[~inside].min()) if (~inside).any() else math.inf
    for g in range(num_groups):
        for h in range(num_groups):
            if h != g:  # beam g leaves z_i for |g - h| d_z beyond z_j, on its side (g < h: above)
                side = 1.0 if g < h else -1.0
                dist = abs(g - h) * rel.d_z_m + side * rise
                cross[g, h] = travel_from_rest_s(dist, vz, az)  # item 24
                if num_groups == 2:  # item 27, at least item 24's
                    cross[g, h] = np.maximum(cross[g, h], np.minimum(rest_to_rest_s(dist, vz, az), d_out))
    mem = member[:, win]  # [G, n]
    same = np.full((num_groups, n, n), np.inf)
    for g in range(num_groups):
        outside = member[g] & ~inside
        d_out = float(rel.dur_s[outside].min()) if outside.any() else math.inf
        both = mem[g][:, None] & mem[g][None, :]
        same[g] = np.where(both, np.minimum(rel.beam_gap_s[g][np.ix_(win, win)], tz + d_out), np.inf)
    return same, cross, mem


def window_gaps_s(rel: Relaxation, win: np.ndarray) -> np.ndarray:
    """``gap [n, n]``: least time from ``win[i]``'s grasp end to ``win[j]``'s extension start.

    When ``j`` is the window's next pick after ``i`` (module docstring); ``inf`` on the
    diagonal and where no group assignment allows the pair.
    """
    same, cross, mem = window_gap_cases(rel, win)
    gap = same.min(axis=0)
    for g in range(len(rel.groups)):
        for h in range(len(rel.groups)):
            if h != g:
                pair = mem[g][:, None] & mem[h][None, :]
                gap = np.where(pair, np.minimum(gap, cross[g, h]), gap)
    np.fill_diagonal(gap, np.inf)
    return gap


def window_setup_value(rel: Relaxation, win: np.ndarray, heads_s: np.ndarray) -> float:
    """The bound of one window: min over assignments of head + work + gaps + tail (0: none exists)."""
    n = len(win)
    gap = window_gaps_s(rel, win)
    mat = np.full((n + 1, n + 1), BIG_S)  # rows: successors (window picks, then the end)
    mat[:n, :n] = np.where(np.isfinite(gap.T), gap.T, BIG_S)  # [successor j, predecessor i]
    mat[:n, n] = heads_s[win]  # the start precedes j
    mat[:n, :] += rel.dur_s[win][:, None]
    mat[n, :n] = rel.tail_s[win]  # i precedes the end
    rows, cols = min_cost_assignment(mat)
    value = float(mat[rows, cols].sum())
    return 0.0 if value >= BIG_S else value


def window_setup_bound(rel: Relaxation, windows: list[np.ndarray], heads_s: np.ndarray) -> float:
    """The largest :func:`window_setup_value` over ``windows`` (the height windows of ``rel``).

    Args:
        rel: The relaxation's data.
        windows: Index arrays into ``rel.fruits`` (:func:`harvestplan.planners.cpsat_model.height_windows`).
        heads_s: ``[m]`` each fruit's earliest extension start (as the Jackson bound's heads).
    """
    return max((window_setup_value(rel, win, heads_s) for win in windows if len(win) > 1), default=0.0)
