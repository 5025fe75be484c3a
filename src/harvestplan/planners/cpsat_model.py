"""Data and CP-SAT models of the relaxation behind the ``cpsat`` planner's lower bound.

Two models of the same relaxed robot (docs/lower_bound.md proves both bound the simulator):

* ``"beam"`` (v1, kept for comparison): each group's beam is one machine; a fruit occupies
  it for its extend + grasp; the approach is a sequence-dependent setup (beam z travel).
* ``"arms"`` (v2, default): per fruit an approach start ``A``, an extension start ``S`` and
  a beam interval ``[A, S + D)``; per (fruit, arm) an optional arm interval ``[A, place end)``;
  a circuit per beam (z travel) and per arm (x travel); the approach ``S - A`` is at least
  the travel that pushes cannot shorten; vertical interference between groups: fruits whose
  heights differ by less than ``d_z`` are picked one at a time (a no-overlap per height
  window), and fruits that would invert the beams are too (pairs).

:func:`jackson_window_bound` is the analytic form of the height windows (the preemptive
one-machine bound with heads and tails).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harvestplan.planners.beam_arcs import assignment_load_bound, beam_arc_costs, incoming_setups
from harvestplan.planners.state import PlanningState
from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import state as ks

UNIT_S = 1e-3
Z_EPS_M = 1e-6  # pairs closer than d_z by less than this are left out (float safety)


def floor_ms(x_s: float) -> int:
    """Seconds to whole milliseconds, rounded down (slightly, so float noise cannot round up)."""
    return max(0, int(math.floor(x_s / UNIT_S - 1e-6)))


@dataclass(frozen=True)
class Relaxation:
    """Data of the relaxed problem (times in seconds; ``m`` open fruits, ``A`` arms, ``G`` groups).

    Attributes:
        fruits: Open fruit ids ``[m]``.
        groups: Per group, the indices into ``fruits`` it can reach.
        dur_s: Extend + grasp of each fruit ``[m]``.
        tail_s: Retract + place of each fruit ``[m]``.
        first_s: ``[G, m]`` lower bound of the setup before a group's first fruit.
        any_s: ``[G, m]`` lower bound of the time before any fruit's extension (beam travel).
        setup_s: ``[m, m]`` beam travel time between two fruits.
        release_s: ``[G]`` time each beam becomes free.
        pos: Fruit positions ``[m, 3]``.
        reach: ``[m, A]`` which arm reaches which fruit.
        arm_x0: ``[A]`` arm x at the state; ``arm_release_s [A]`` when each arm is available.
        grp_z0: ``[G]`` beam heights at the state.
        grp_off: ``[G + 1]`` arm offsets of the groups.
        ext_s: Extension time of each fruit ``[m]``; ``t_place_s`` the placement time.
        xtime_s: ``[m, m]`` arm x travel time between fruits; ``x0time_s [A, m]`` from each arm's x.
        d_z_m: Vertical safety distance between neighbouring beams.
        beam_gap_s: ``[G, m, m]`` least time from ``i``'s grasp end to ``j``'s extension start
            when ``j`` is group ``g``'s next pick after ``i`` (beam travel and beam sharing:
            :func:`harvestplan.planners.beam_arcs.beam_arc_costs`; inf where ``g`` misses one).
        d_x_m: Horizontal safety distance between neighbouring arms of a group.
        axes: ``(v_x, a_x, v_z, a_z)`` of the x and z axes.
    """

    fruits: np.ndarray
    groups: tuple[np.ndarray, ...]
    dur_s: np.ndarray
    tail_s: np.ndarray
    first_s: np.ndarray
    any_s: np.ndarray
    setup_s: np.ndarray
    release_s: np.ndarray
    pos: np.ndarray
    reach: np.ndarray
    arm_x0: np.ndarray
    arm_release_s: np.ndarray
    grp_z0: np.ndarray
    grp_off: np.ndarray
    ext_s: np.ndarray
    t_place_s: float
    xtime_s: np.ndarray
    x0time_s: np.ndarray
    d_z_m: float
    beam_gap_s: np.ndarray
    d_x_m: float
    axes: tuple[float, float, float, float]


def relaxation(state: PlanningState) -> Relaxation:
    """Build the relaxation's data from a planning state (all times via ``axis_time``)."""
    r = state.robot
    vx, ax = r.axis_x.v_max_mps, r.axis_x.a_max_mps2
    vz, az = r.axis_z.v_max_mps, r.axis_z.a_max_mps2
    fruits = state.open_fruits()
    p = state.pos[fruits]
    m, num_groups = len(fruits), r.num_groups
    ext = np.array([axis_time(y, r.axis_y.v_max_mps, r.axis_y.a_max_mps2) for y in p[:, 1]])
    setup = np.array([[axis_time(p[i, 2] - p[j, 2], vz, az) for j in range(m)] for i in range(m)]).reshape(m, m)
    xtime = np.array([[axis_time(p[i, 0] - p[j, 0], vx, ax) for j in range(m)] for i in range(m)]).reshape(m, m)
    arm_x0 = ks.arm_xs(state.kernel).copy()
    x0time = np.array([[axis_time(p[i, 0] - x, vx, ax) for i in range(m)] for x in arm_x0]).reshape(len(arm_x0), m)
    reach = state.reach[fruits].reshape(m, state.reach.shape[1])
    first, any_ = np.zeros((num_groups, m)), np.zeros((num_groups, m))
    groups = []
    for g in range(num_groups):
        lo, hi = int(r.group_arm_offsets[g]), int(r.group_arm_offsets[g + 1])
        idx = [i for i in range(m) if reach[i, lo:hi].any()]
        groups.append(np.array(idx, dtype=np.int64))
        z0 = ks.beam_zs(state.kernel)[g]
        for i in idx:
            tz = axis_time(p[i, 2] - z0, vz, az)
            first[g, i], any_[g, i] = max(tz, min(x0time[a, i] for a in range(lo, hi) if reach[i, a])), tz
    release = np.maximum(ks.group_helds_s(state.kernel), state.now_s)
    arm_release = np.maximum(ks.arm_avails_s(state.kernel), state.now_s)
    gap = beam_arc_costs(p.reshape(m, 3), reach, np.asarray(r.group_arm_offsets, dtype=np.int64), ext.reshape(m),
                         float(r.t_place_s), float(r.d_x_m), vx, ax, vz, az)
    return Relaxation(fruits, tuple(groups), ext + r.t_grasp_s, ext + r.t_place_s, first, any_, setup, release,
                      p.copy(), reach.copy(), arm_x0, arm_release, ks.beam_zs(state.kernel).copy(),
                      np.asarray(r.group_arm_offsets, dtype=np.int64), ext, float(r.t_place_s), xtime, x0time,
                      float(r.d_z_m), gap, float(r.d_x_m), (float(vx), float(ax), float(vz), float(az)))


def analytic_bound(rel: Relaxation) -> float:
    """Simple bounds: the hardest single fruit, and the AEG work shared over the groups."""
    m = len(rel.fruits)
    if m == 0:
        return 0.0
    num_groups = len(rel.groups)
    single = np.full(m, np.inf)
    only = [np.zeros(m, dtype=bool) for _ in range(num_groups)]
    count = np.zeros(m, dtype=np.int64)
    for g, idx in enumerate(rel.groups):
        single[idx] = np.minimum(single[idx], rel.release_s[g] + rel.any_s[g, idx] + rel.dur_s[idx] + rel.tail_s[idx])
        count[idx] += 1
        only[g][idx] = True
    bound = float(single.max())
    tail_min = float(rel.tail_s.min())
    bound = max(bound, float(rel.dur_s.sum()) / num_groups + float(rel.release_s.min()) + tail_min)
    for g in range(num_groups):
        mine = only[g] & (count == 1)
        if mine.any():
            bound = max(bound, rel.release_s[g] + float(rel.dur_s[mine].sum()) + last_tail_s(rel, g, mine))
    return bound


def setup_load_bound(rel: Relaxation) -> float:
    """Load bounds with each pick's least beam gap (docs/lower_bound.md, items 17 and 19).

    ``s_{g,f}`` is the least time from the beam's previous grasp end (or release) to ``S_f``:
    the least :attr:`Relaxation.beam_gap_s` from another fruit ``g`` reaches (beam travel and
    beam sharing), or the first-pick setup. The beams share ``sum_f min_g (D_f + s_{g,f})``
    (or, tighter, an assignment of predecessors); per group, the fruits only it reaches give
    a bound on their own.
    """
    m, num_groups = len(rel.fruits), len(rel.groups)
    if m == 0:
        return 0.0
    cost = np.minimum(rel.first_s, incoming_setups(rel.beam_gap_s, rel.groups)) + rel.dur_s[None, :]
    for g, idx in enumerate(rel.groups):
        mask = np.ones(m, dtype=bool)
        mask[idx] = False
        cost[g, mask] = np.inf
    tail_min = float(rel.tail_s.min())
    release_min = float(rel.release_s.min())
    bound = float(cost.min(axis=0).sum()) / num_groups + release_min + tail_min
    bound = max(bound, assignment_load_bound(rel.beam_gap_s, rel.first_s, rel.dur_s, rel.groups, release_min,
                                             tail_min))
    only = np.isfinite(cost).sum(axis=0) == 1
    for g in range(num_groups):
        mine = only & np.isfinite(cost[g])
        if mine.any():
            bound = max(bound, float(rel.release_s[g]) + float(cost[g, mine].sum()) + last_tail_s(rel, g, mine))
    return bound


def last_tail_s(rel: Relaxation, g: int, mine: np.ndarray) -> float:
    """Least time after the work of ``mine`` (a mask of fruits only group ``g`` reaches) to the makespan.

    ``g``'s last pick is one of ``mine`` (its tail) or another fruit ``g`` reaches, whose
    extend + grasp and tail both come after ``mine``'s work (docs/lower_bound.md item 22).
    """
    others = np.zeros(len(rel.fruits), dtype=bool)
    others[rel.groups[g]] = True
    others &= ~mine
    best = float(rel.tail_s[mine].min())
    if others.any():
        best = min(best, float((rel.dur_s[others] + rel.tail_s[others]).min()))
    return best


def height_windows(rel: Relaxation) -> list[np.ndarray]:
    """Maximal sets of fruits whose heights span less than ``d_z`` (each is picked one at a time)."""
    z = rel.pos[:, 2]
    order = np.argsort(z, kind="stable")
    out: list[np.ndarray] = []
    last_end = -1
    for k, i in enumerate(order):
        end = k
        while end + 1 < len(order) and z[order[end + 1]] - z[i] < rel.d_z_m - Z_EPS_M:
            end += 1
        if end > last_end and end > k:
            out.append(order[k:end + 1].copy())
        last_end = max(last_end, end)
    return out


def window_heads(rel: Relaxation) -> np.ndarray:
    """``[m]``: each fruit's earliest extension start (min over the groups reaching it of release + beam travel)."""
    heads = np.zeros(len(rel.fruits))
    for i in range(len(rel.fruits)):
        starts = [rel.release_s[g] + rel.any_s[g, i] for g, idx in enumerate(rel.groups) if i in set(idx.tolist())]
        heads[i] = min(starts) if starts else 0.0
    return heads


def jackson_window_bound(rel: Relaxation) -> float:
    """Preemptive one-machine bound (Jackson's rule) over every height window.

    Jobs: the window's fruits; head = earliest extension start (min over groups of release +
    beam travel), processing = extend + grasp, tail = retract + place.
    """
    best = 0.0
    heads = window_heads(rel)
    for win in height_windows(rel):
        r, p, q = heads[win], rel.dur_s[win].copy(), rel.tail_s[win]
        t, done, value = float(r.min()), np.zeros(len(win), dtype=bool), 0.0
        while not done.all():
            ready = np.flatnonzero(~done & (r <= t + 1e-12))
            if len(ready) == 0:
                t = float(r[~done].min())
                continue
            j = ready[np.argmax(q[ready])]
            later = r[~done & (r > t + 1e-12)]
            run = p[j] if len(later) == 0 else min(p[j], float(later.min()) - t)
            t += run
            p[j] -= run
            if p[j] <= 1e-12:
                done[j] = True
                value = max(value, t + q[j])
        best = max(best, value)
    return best


def build_model_beam(rel: Relaxation, lower_s: float):  # noqa: ANN201 - (CpModel, makespan, starts, present)
    """The v1 model: beams as machines, extend + grasp intervals, beam travel as setups."""
    from ortools.sat.python import cp_model

    m = len(rel.fruits)
    dur = [floor_ms(d) for d in rel.dur_s]
    tail = [floor_ms(t) for t in rel.tail_s]
    horizon = _horizon(rel)
    model = cp_model.CpModel()
    makespan = model.new_int_var(min(floor_ms(lower_s), horizon), horizon, "makespan")
    starts: dict[tuple[int, int], Any] = {}
    present: dict[tuple[int, int], Any] = {}
    for g, idx in enumerate(rel.groups):
        intervals, arcs = [], []
        rel_g = floor_ms(float(rel.release_s[g]))
        for i in idx:
            s = model.new_int_var(rel_g + floor_ms(rel.any_s[g, i]), horizon, f"start_g{g}_f{i}")
            p = model.new_bool_var(f"present_g{g}_f{i}")
            starts[g, i], present[g, i] = s, p
            intervals.append(model.new_optional_fixed_size_interval_var(s, dur[i], p, f"aeg_g{g}_f{i}"))
            model.add(makespan >= s + dur[i] + tail[i]).only_enforce_if(p)
            lit0 = model.new_bool_var(f"first_g{g}_f{i}")
            model.add(s >= rel_g + floor_ms(rel.first_s[g, i])).only_enforce_if(lit0)
            arcs += [(0, int(i) + 1, lit0), (int(i) + 1, 0, model.new_bool_var(f"last_g{g}_f{i}")),
                     (int(i) + 1, int(i) + 1, ~p)]
            for j in idx:
                if j != i:
                    lit = model.new_bool_var(f"arc_g{g}_f{i}_f{j}")
                    arcs.append((int(i) + 1, int(j) + 1, lit))
        arcs.append((0, 0, model.new_bool_var(f"empty_g{g}")))
        model.add_circuit(arcs)
        model.add_no_overlap(intervals)
        for u, v, arc_lit in arcs:
            if u > 0 and v > 0 and u != v:
                i, j = u - 1, v - 1
                model.add(starts[g, j] >= starts[g, i] + dur[i] + floor_ms(rel.setup_s[i, j])).only_enforce_if(arc_lit)
    for i in range(m):
        model.add_exactly_one(present[g, i] for g in range(len(rel.groups)) if (g, i) in present)
    model.minimize(makespan)
    return model, makespan, starts, present


def _horizon(rel: Relaxation) -> int:
    """A makespan no optimal relaxed schedule exceeds (every fruit one after another, worst setups)."""
    m = len(rel.fruits)
    worst = max(float(rel.setup_s.max(initial=0.0)), float(rel.xtime_s.max(initial=0.0)),
                float(rel.x0time_s.max(initial=0.0)), float(rel.first_s.max(initial=0.0)))
    return int(sum(floor_ms(d + t) + 2 for d, t in zip(rel.dur_s, rel.tail_s)) + (m + 1) * (floor_ms(worst) + 1)
               + floor_ms(float(max(rel.release_s.max(initial=0.0), rel.arm_release_s.max(initial=0.0)))) + 1)
