"""The simulator's kernel: the coupling rules of MODEL.md sec. 3-6, compiled with numba.

This module is the one place where picks are timed and conflicts between arms are resolved.
The step-by-step :class:`harvestplan.sim.simulator.Simulator` (used by the Markov game and the
online planners) and the whole-plan executor :func:`run_plan_kernel` (used by search
planners, tens of thousands of times) both call :func:`commit` and :func:`resolve`,
so they cannot disagree. Numba compiles it; with ``NUMBA_DISABLE_JIT=1`` the same source runs
as plain Python (the readable reference path that tests compare against).

State is one :class:`harvestplan.sim.state.KernelState` (its fields and status codes are
documented there); every function here takes it as its first argument.

Rules, in the words of MODEL.md:

* AEG holds the group's beam; the next decision of the group is at the grasp's end
  (the sibling then approaches while the first arm retracts and places, Fig. 2e).
* An arm moves along x only when retracted; siblings in the way are pushed aside
  (chain avoidance) once retracted, and waited for while extended.
* A neighbouring beam in the way is pushed along z when it is free and at rest, and waited
  for while it is held (one of its arms in AEG, Fig. 2b-2c). A beam whose committed motion
  overlaps ours in a way that could break ``d_z`` is waited for until that motion ends.
* Pushed arms and beams start moving together with the pusher, on the same trapezoidal
  profile; since each pushed distance is at most the pusher's, the gap only shrinks
  monotonically to its final value, so safety distances hold at every instant
  (docs/model.md gives the argument).
* The outcome of an attempt is known at the end of its grasp.
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.platform_profile import has_profile, intercept_profile_s, plat_dx, plat_t, plat_x
from harvestplan.sim.tracking import intercept_s
from harvestplan.sim.state import (
    AF_AVAIL, AF_MOVE_OK, AF_X, AF_X_PREV, EPS, FI_ATTEMPTS, FI_INFLIGHT, FI_STATUS, GF_FREE, GF_HELD,
    GF_MOTION_END, GF_OLD_END, GF_Z, GF_Z_HI, GF_Z_LO, GF_Z_PREV, GI_ARM, GI_DONE, GI_FRUIT, MI_COMMITS,
    MI_MAKESPAN, MI_STEPS, RP_ARM_X0, RP_AX, RP_AY, RP_AZ, RP_DX, RP_DZ, RP_TGRASP, RP_TPLACE, RP_VPLAT, RP_VX, RP_VY,
    RP_VZ, KernelState, fruit_available, is_available, is_finished,
)
from harvestplan.util.jit import njit

# wait causes (see harvestplan.sim.trace.WAIT_CAUSES)
CAUSE_NONE = 0
CAUSE_ARM_BUSY = 1
CAUSE_BEAM_MOVING = 2
CAUSE_SIBLING_EXTENDED = 3
CAUSE_OTHER_GROUP_AEG = 4
CAUSE_OTHER_GROUP_MOVING = 5

# commit output vector layout
OUT_START, OUT_WAIT_FROM, OUT_CAUSE, OUT_APP_END, OUT_EXT_END, OUT_GRASP_END = range(6)
OUT_RET_END, OUT_PLACE_END, OUT_X0, OUT_Z0, OUT_NPUSH = range(6, 11)
OUT_X_INT, OUT_X_REST = 11, 12  # x at the approach's end, x after tracking (= the fruit's x when stationary)
OUT_PUSH0 = 13
PUSH_STRIDE = 5  # kind (0 arm x, 1 beam z), id, p0, p1, duration
PUSH_ARM_X, PUSH_BEAM_Z = 0, 1


@njit(cache=True)
def out_size(num_arms: int, num_groups: int) -> int:
    """Length of the commit output vector for a robot of this size."""
    return OUT_PUSH0 + PUSH_STRIDE * (num_arms + num_groups)


@njit(cache=True, inline="always")
def out_start_s(out: np.ndarray) -> float:
    """Start of the committed pick's approach (after every wait)."""
    return out[OUT_START]


@njit(cache=True, inline="always")
def out_wait_from_s(out: np.ndarray) -> float:
    """Time from which the committed pick waited (its decision, or its arm's availability)."""
    return out[OUT_WAIT_FROM]


@njit(cache=True, inline="always")
def out_grasp_end_s(out: np.ndarray) -> float:
    """End of the committed pick's grasp (its group's next decision)."""
    return out[OUT_GRASP_END]


@njit(cache=True, inline="always")
def out_place_end_s(out: np.ndarray) -> float:
    """End of the committed pick's placement."""
    return out[OUT_PLACE_END]


@njit(cache=True)
def group_has_work(s: KernelState, g: int, t: float) -> bool:
    """Some available fruit is reachable by an arm of group ``g`` at time ``t``."""
    return _group_has_work(s.fruit_i, s.appear, s.reach, s.grp_off, g, t)


@njit(cache=True)
def _group_has_work(fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, g: int,
                    t: float) -> bool:
    """:func:`group_has_work` on the state's arrays."""
    num_arms = reach.shape[1]
    lo, hi = grp_off[g], grp_off[g + 1]
    for f in range(fruit_i.shape[0]):
        if fruit_available(fruit_i, appear, num_arms, f, t):
            for a in range(lo, hi):
                if reach[f, a]:
                    return True
    return False


@njit(cache=True)
def resolve(s: KernelState, t: float) -> None:
    """Apply the outcome of every attempt whose grasp ended by ``t`` (MODEL.md sec. 6).

    Status codes (see :mod:`harvestplan.sim.state`): ``1 + arm`` picked, ``1 + A + arm``
    failed (still on the tree), ``2A + 1`` invalid (here: dropped).
    """
    _resolve(s.grp_f, s.grp_i, s.fruit_i, s.need, s.drop, s.reach.shape[1], t)


@njit(cache=True)
def _resolve(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, need: np.ndarray, drop: np.ndarray,
             num_arms: int, t: float) -> None:
    """:func:`resolve` on the state's arrays."""
    for g in range(grp_f.shape[0]):
        f = grp_i[g, GI_FRUIT]
        if f >= 0 and grp_f[g, GF_HELD] <= t + EPS:
            arm = grp_i[g, GI_ARM]
            fruit_i[f, FI_ATTEMPTS] += 1
            fruit_i[f, FI_INFLIGHT] = 0
            grp_i[g, GI_FRUIT] = -1
            grp_i[g, GI_ARM] = -1
            att = fruit_i[f, FI_ATTEMPTS]
            if att >= need[f]:
                fruit_i[f, FI_STATUS] = 1 + arm
            elif drop[f] == att:
                fruit_i[f, FI_STATUS] = 2 * num_arms + 1
            else:
                fruit_i[f, FI_STATUS] = 1 + num_arms + arm


@njit(cache=True)
def _pending_wake(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray,
                  grp_off: np.ndarray, g: int, t: float) -> float:
    """Earliest later time at which group ``g`` could get work: an outcome or a new detection."""
    wake = np.inf
    for h in range(grp_f.shape[0]):
        if grp_i[h, GI_FRUIT] >= 0 and grp_f[h, GF_HELD] > t + EPS:
            wake = min(wake, grp_f[h, GF_HELD])
    num_arms = reach.shape[1]
    for f in range(fruit_i.shape[0]):
        if appear[f] > t + EPS and appear[f] < wake and not is_finished(fruit_i[f, FI_STATUS], num_arms):
            for a in range(grp_off[g], grp_off[g + 1]):
                if reach[f, a]:
                    wake = appear[f]
                    break
    return wake


@njit(cache=True)
def next_decision(s: KernelState) -> int:
    """Advance to the next group that waits for a decision (Algorithm 1); -1 when none is left.

    The deciding group is the unfinished one that becomes free first; on a tie the upper
    group (lower index) decides first. A free group with nothing it can reach sleeps until
    the next attempt outcome or detection that could give it work, and is finished when no
    such event is pending.
    """
    return _next_decision(s.grp_f, s.grp_i, s.fruit_i, s.need, s.drop, s.appear, s.reach, s.grp_off)


@njit(cache=True)
def _next_decision(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, need: np.ndarray, drop: np.ndarray,
                   appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray) -> int:
    """:func:`next_decision` on the state's arrays."""
    num_arms = reach.shape[1]
    while True:
        g = -1
        best = np.inf
        for h in range(grp_f.shape[0]):
            if grp_i[h, GI_DONE] == 0 and grp_f[h, GF_FREE] < best - EPS:
                best = grp_f[h, GF_FREE]
                g = h
        if g < 0:
            return -1
        _resolve(grp_f, grp_i, fruit_i, need, drop, num_arms, best)
        if _group_has_work(fruit_i, appear, reach, grp_off, g, best):
            return g
        wake = _pending_wake(grp_f, grp_i, fruit_i, appear, reach, grp_off, g, best)
        if wake == np.inf:
            grp_i[g, GI_DONE] = 1
        else:
            grp_f[g, GF_FREE] = wake


@njit(cache=True)
def advance(s: KernelState) -> int:
    """:func:`next_decision`; when no group is left, every pending outcome is applied."""
    g = next_decision(s)
    if g < 0:
        resolve(s, np.inf)
    return g


@njit(cache=True)
def _note(cause_time: float, cause: int, best_time: float, best_cause: int) -> tuple[float, int]:
    if cause_time > best_time + EPS:
        return cause_time, cause
    return best_time, best_cause


@njit(cache=True)
def _move_beam(grp_f: np.ndarray, h: int, t: float, z0: float, z1: float, end: float) -> None:
    """Commit a z motion of beam ``h`` from ``z0`` to ``z1`` ending at ``end``, decided at ``t``.

    Motions of one beam follow each other in time. The previous last motion, if it is still
    pending at ``t``, joins the hull ``[GF_Z_LO, GF_Z_HI]`` of earlier pending motions (ending
    at ``GF_OLD_END``): a later decision (start >= its own decision time >= ``t``) may overlap
    them in time, so :func:`_swept_range` must still see them.
    """
    if grp_f[h, GF_MOTION_END] > t + EPS:
        lo = min(grp_f[h, GF_Z_PREV], grp_f[h, GF_Z])
        hi = max(grp_f[h, GF_Z_PREV], grp_f[h, GF_Z])
        if grp_f[h, GF_OLD_END] > t + EPS:
            lo = min(lo, grp_f[h, GF_Z_LO])
            hi = max(hi, grp_f[h, GF_Z_HI])
        grp_f[h, GF_Z_LO] = lo
        grp_f[h, GF_Z_HI] = hi
        grp_f[h, GF_OLD_END] = grp_f[h, GF_MOTION_END]
    grp_f[h, GF_Z_PREV] = z0
    grp_f[h, GF_Z] = z1
    grp_f[h, GF_MOTION_END] = end


@njit(cache=True)
def _swept_range(grp_f: np.ndarray, h: int, start: float) -> tuple[float, float]:
    """Lowest and highest z of beam ``h`` from ``start`` on, over its pending committed motions."""
    lo = min(grp_f[h, GF_Z_PREV], grp_f[h, GF_Z])
    hi = max(grp_f[h, GF_Z_PREV], grp_f[h, GF_Z])
    if grp_f[h, GF_OLD_END] > start + EPS:
        lo = min(lo, grp_f[h, GF_Z_LO])
        hi = max(hi, grp_f[h, GF_Z_HI])
    return lo, hi


@njit(cache=True, inline="always")
def _push_chain(ent_f: np.ndarray, col: int, ready_a: int, ready_b: int, why: int, kind: int, first: int, stop: int,
                step: int, p: float, up: bool, gap: float, start: float, cause: int, out: np.ndarray,
                npush: int) -> tuple[float, int, int, int, float]:
    """Collect the chain of entities pushed aside by a move to ``p`` (MODEL.md sec. 4).

    Entities ``first, first + step, ...`` (before ``stop``) are rows of ``ent_f``: arms along x
    (``arm_f``, ``kind`` 0) or beams along z (``grp_f``, ``kind`` 1), at column ``col``. Each must
    end at least ``gap`` beyond its predecessor (higher when ``up``, else lower); the chain
    stops at the first that already is. A pushed entity is waited for until
    ``max(ent_f[e, ready_a], ent_f[e, ready_b])`` (an arm until it is retracted, a beam until it
    is released and at rest), with wait cause ``why``. Pushes are appended to ``out`` from
    slot ``npush``.

    Returns:
        ``(start, cause, npush, last, last_new)``: the start and its binding cause with the
        chain's waits noted, the push count, the last pushed entity (-1 when none; it has not
        moved yet, so its old position is still ``ent_f[last, col]``) and its new position
        (``p`` when none).
    """
    last, prev = -1, p
    e = first - step
    while True:
        e += step
        if e == stop:
            break
        need = prev + gap if up else prev - gap
        cur = ent_f[e, col]
        in_way = cur < need - EPS if up else cur > need + EPS
        if not in_way:
            break
        start, cause = _note(max(ent_f[e, ready_a], ent_f[e, ready_b]), why, start, cause)
        k = OUT_PUSH0 + PUSH_STRIDE * npush
        out[k], out[k + 1], out[k + 2], out[k + 3] = float(kind), e, cur, need
        npush += 1
        prev = need
        last = e
    return start, cause, npush, last, prev


@njit(cache=True)
def _wait_for_moving_neighbour(grp_f: np.ndarray, h: int, above: bool, z_lo: float, z_hi: float, dz: float,
                               start: float, cause: int) -> tuple[float, int]:
    """Wait for beam ``h`` next to the moving block ``[z_lo, z_hi]`` while its own motion could break ``d_z``."""
    if grp_f[h, GF_MOTION_END] > start + EPS:
        lo, hi = _swept_range(grp_f, h, start)
        gap = lo - z_hi if above else z_lo - hi
        if gap < dz - EPS:
            start, cause = _note(grp_f[h, GF_MOTION_END], CAUSE_OTHER_GROUP_MOVING, start, cause)
    return start, cause


@njit(cache=True, inline="always")
def _earliest_start(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, pos: np.ndarray, grp_off: np.ndarray,
                    g: int, f: int, arm: int, t: float, out: np.ndarray, x_right: float,
                    x_left: float, floor: float, floor_cause: int) -> tuple[float, int, int]:
    """Earliest start of the pick, its binding wait cause and the avoidance pushes (into ``out``).

    The picking arm sweeps ``[x_left, x_right]`` along x (both the fruit's x when stationary; the
    tracking sweep under continuous motion, docs/model.md sec. 9); the start is at least
    ``floor``. Returns ``(start, cause, npush)``.
    """
    dx, dz = rp[RP_DX], rp[RP_DZ]
    fz = pos[f, 2]
    lo, hi = grp_off[g], grp_off[g + 1]
    num_groups = grp_f.shape[0]
    start, cause = t, CAUSE_NONE
    start, cause = _note(floor, floor_cause, start, cause)
    start, cause = _note(arm_f[arm, AF_AVAIL], CAUSE_ARM_BUSY, start, cause)
    start, cause = _note(grp_f[g, GF_MOTION_END], CAUSE_BEAM_MOVING, start, cause)
    # siblings pushed aside along x, then other beams along z (groups above stay >= d_z higher)
    arms, beams = PUSH_ARM_X, PUSH_BEAM_Z
    start, cause, npush, _, _ = _push_chain(arm_f, AF_X, AF_MOVE_OK, AF_MOVE_OK, CAUSE_SIBLING_EXTENDED, arms, arm + 1,
                                            hi, 1, x_right, True, dx, start, cause, out, 0)
    start, cause, npush, _, _ = _push_chain(arm_f, AF_X, AF_MOVE_OK, AF_MOVE_OK, CAUSE_SIBLING_EXTENDED, arms, arm - 1,
                                            lo - 1, -1, x_left, False, dx, start, cause, out, npush)
    start, cause, npush, top, top_new = _push_chain(grp_f, GF_Z, GF_HELD, GF_MOTION_END, CAUSE_OTHER_GROUP_AEG, beams,
                                                    g - 1, -1, -1, fz, True, dz, start, cause, out, npush)
    start, cause, npush, bottom, bot_new = _push_chain(grp_f, GF_Z, GF_HELD, GF_MOTION_END, CAUSE_OTHER_GROUP_AEG,
                                                       beams, g + 1, num_groups, 1, fz, False, dz, start, cause, out,
                                                       npush)
    top = g if top < 0 else top
    bottom = g if bottom < 0 else bottom
    top_old, bot_old = grp_f[top, GF_Z], grp_f[bottom, GF_Z]
    # a beam just outside the moving block whose own committed motion is not over yet
    if top > 0:
        start, cause = _wait_for_moving_neighbour(grp_f, top - 1, True, 0.0, max(top_old, top_new), dz, start, cause)
    if bottom < num_groups - 1:
        start, cause = _wait_for_moving_neighbour(grp_f, bottom + 1, False, min(bot_old, bot_new), 0.0, dz, start,
                                                  cause)
    return start, cause, npush


@njit(cache=True, inline="always")
def _apply_pushes(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, t: float, start: float, npush: int,
                  out: np.ndarray, makespan: float) -> float:
    """Commit the avoidance moves in ``out`` (all start with the approach); returns the makespan."""
    for i in range(npush):
        k = OUT_PUSH0 + PUSH_STRIDE * i
        ent = int(out[k + 1])
        p0, p1 = out[k + 2], out[k + 3]
        if out[k] == PUSH_ARM_X:
            dur = axis_time(p1 - p0, rp[RP_VX], rp[RP_AX])
            arm_f[ent, AF_X_PREV] = p0
            arm_f[ent, AF_X] = p1
            arm_f[ent, AF_MOVE_OK] = max(arm_f[ent, AF_MOVE_OK], start + dur)
            arm_f[ent, AF_AVAIL] = max(arm_f[ent, AF_AVAIL], start + dur)
        else:
            dur = axis_time(p1 - p0, rp[RP_VZ], rp[RP_AZ])
            _move_beam(grp_f, ent, t, p0, p1, start + dur)
        out[k + 4] = dur
        makespan = max(makespan, start + dur)
    return makespan


@njit(cache=True, inline="always")
def platform_speed(rp: np.ndarray) -> float:
    """Speed of continuous platform motion (0: the stationary model, whose ``rp`` has 10 entries)."""
    return rp[RP_VPLAT] if rp.shape[0] > RP_VPLAT else 0.0


@njit(cache=True)
def _moving_start(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, pos: np.ndarray, grp_off: np.ndarray,
                  g: int, f: int, arm: int, t: float, x0: float, t_z: float, t_ext: float,
                  v: float, out: np.ndarray) -> tuple[float, int, int, float, float, float]:
    """Start, cause, pushes, approach time, intercept x and x after tracking of a pick of a moving fruit.

    The fruit's platform-frame x is ``pos[f, 0] - v t`` (``pos[f, 0] - P(t)`` under a speed
    profile, :mod:`harvestplan.sim.platform_profile`). The approach meets it
    (:func:`harvestplan.sim.tracking.intercept_s`, not before the fruit enters the arm's reach);
    during extension and grasp the arm tracks it, sweeping ``[x_rest, x_int]``, and the
    siblings' push chains are computed from that sweep. The sweep depends on the start and the
    start on the chains' waits, so the two are iterated: the start only grows, through finitely
    many wait times, until the chains of the current sweep ask for no later start. ``start`` is
    ``inf`` when the sweep would leave the arm's reach (not feasible; nothing is changed).
    """
    fx = pos[f, 0]
    x_min = rp[RP_ARM_X0 + 2 * arm]
    x_max = rp[RP_ARM_X0 + 2 * arm + 1]
    base = RP_ARM_X0 + 2 * arm_f.shape[0]  # a speed profile follows the arms' ranges (sim/platform_profile.py)
    prof = has_profile(rp, base)
    track = v * (t_ext + rp[RP_TGRASP])
    start, cause = t, CAUSE_NONE
    npush, t_app, x_int = 0, 0.0, fx
    for _ in range(8 + 2 * (arm_f.shape[0] + grp_f.shape[0])):
        t_enter = max(0.0, plat_t(rp, base, fx - x_max) - start)
        if prof:
            t_app = intercept_profile_s(rp, base, fx - plat_x(rp, base, start) - x0, start, max(t_z, t_enter),
                                        rp[RP_VX], rp[RP_AX])
            track = plat_dx(rp, base, start + t_app, t_ext + rp[RP_TGRASP])
        else:
            t_app = intercept_s(fx - v * start - x0, v, max(t_z, t_enter), rp[RP_VX], rp[RP_AX])
        x_int = fx - plat_x(rp, base, start + t_app)
        s2, c2, npush = _earliest_start(rp, arm_f, grp_f, pos, grp_off, g, f, arm, t, out, x_int, x_int - track, start, cause)
        if s2 <= start + EPS:
            if x_int - track < x_min - EPS:
                return np.inf, cause, 0, t_app, x_int, x_int - track
            return start, cause, npush, t_app, x_int, x_int - track
        start, cause = s2, c2
    return np.inf, cause, 0, t_app, x_int, x_int - track


@njit(cache=True)
def expire(t: float, fruit_i: np.ndarray, leave: np.ndarray, num_arms: int) -> None:
    """Continuous motion: open fruits no arm can track any more (``leave [n]`` < ``t``) become invalid (missed)."""
    for f in range(fruit_i.shape[0]):
        if leave[f] < t - EPS and fruit_i[f, FI_INFLIGHT] == 0 and not is_finished(fruit_i[f, FI_STATUS], num_arms):
            fruit_i[f, FI_STATUS] = 2 * num_arms + 1


@njit(cache=True, inline="always")
def commit(s: KernelState, g: int, f: int, arm: int, t: float, out: np.ndarray) -> None:
    """Schedule one pick of fruit ``f`` by global arm ``arm`` of group ``g``, decided at ``t``.

    The caller has checked that the fruit is available and reachable by ``arm``. Writes the
    pick's timing and every avoidance move into ``out`` (layout ``OUT_*``) and updates the
    state (``misc``: makespan, step and commit counters). The pick follows eq. 5: approach
    (x and beam z together, eq. 4), extension, grasp, retraction, placement at the retracted
    pose. Steps: the earliest start with its waits and pushes, the pick's timing (eq. 3-5),
    the pushes, then the picking arm and its beam.
    """
    _commit(s.rp, s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc, s.pos, s.grp_off, g, f, arm, t, out)


@njit(cache=True, inline="always")
def _commit(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray,
            fruit_i: np.ndarray, misc: np.ndarray, pos: np.ndarray, grp_off: np.ndarray, g: int, f: int, arm: int,
            t: float, out: np.ndarray) -> None:
    """:func:`commit` on the state's fields, unpacked once (a field read from the state costs a reference count)."""
    fx, fy, fz = pos[f, 0], pos[f, 1], pos[f, 2]
    wait_from = max(t, arm_f[arm, AF_AVAIL])
    x0 = arm_f[arm, AF_X]
    z0 = grp_f[g, GF_Z]
    t_z = axis_time(fz - z0, rp[RP_VZ], rp[RP_AZ])
    t_ext = axis_time(fy, rp[RP_VY], rp[RP_AY])
    v = platform_speed(rp)
    if v == 0.0:
        start, cause, npush = _earliest_start(rp, arm_f, grp_f, pos, grp_off, g, f, arm, t, out, fx, fx, t, CAUSE_NONE)
        # timing of the pick (eq. 3-5)
        t_app = max(axis_time(fx - x0, rp[RP_VX], rp[RP_AX]), t_z)
        x_int = x_rest = fx
    else:
        start, cause, npush, t_app, x_int, x_rest = _moving_start(rp, arm_f, grp_f, pos, grp_off, g, f, arm, t, x0, t_z, t_ext, v,
                                                                    out)
        if start == np.inf:  # the fruit leaves the arm's reach before it could be tracked: not committed
            out[OUT_GRASP_END] = np.inf
            out[OUT_NPUSH] = 0
            return
    app_end = start + t_app
    ext_end = app_end + t_ext
    grasp_end = ext_end + rp[RP_TGRASP]
    ret_end = grasp_end + t_ext
    place_end = ret_end + rp[RP_TPLACE]
    makespan = _apply_pushes(rp, arm_f, grp_f, t, start, npush, out, max(misc[MI_MAKESPAN], place_end))
    # the picking arm and its beam
    arm_f[arm, AF_X_PREV] = x0
    arm_f[arm, AF_X] = x_rest
    arm_f[arm, AF_MOVE_OK] = ret_end
    arm_f[arm, AF_AVAIL] = place_end
    _move_beam(grp_f, g, t, z0, fz, start + t_z)
    grp_f[g, GF_HELD] = grasp_end
    grp_f[g, GF_FREE] = grasp_end
    grp_i[g, GI_FRUIT] = f
    grp_i[g, GI_ARM] = arm
    fruit_i[f, FI_INFLIGHT] = 1
    out[OUT_START], out[OUT_WAIT_FROM], out[OUT_CAUSE] = start, wait_from, cause
    out[OUT_APP_END], out[OUT_EXT_END], out[OUT_GRASP_END] = app_end, ext_end, grasp_end
    out[OUT_RET_END], out[OUT_PLACE_END] = ret_end, place_end
    out[OUT_X0], out[OUT_Z0], out[OUT_NPUSH] = x0, z0, npush
    out[OUT_X_INT], out[OUT_X_REST] = x_int, x_rest
    misc[MI_MAKESPAN] = makespan
    misc[MI_STEPS] += 1
    misc[MI_COMMITS] += 1


@njit(cache=True)
def decide(s: KernelState, g: int, f: int, arm: int, t: float, out: np.ndarray) -> int:
    """One decision of the simulator: commit ``(f, arm)`` and advance to the next deciding group.

    Returns the next deciding group (-1 when none is left), or -2 when the decision was not
    available (a pass: nothing changes; the caller counts the step).
    """
    if not (s.reach[f, arm] and is_available(s, f, t)):
        return -2
    commit(s, g, f, arm, t, out)
    if out[OUT_GRASP_END] == np.inf:  # continuous motion: the arm could not track the fruit (a pass)
        return -2
    return advance(s)


@njit(cache=True)
def decide_held(s: KernelState, g: int, f: int, arm: int, t: float, out: np.ndarray) -> int:
    """:func:`decide` without advancing (an outside clock says who decides next): -1, or -2 for a pass."""
    if not (s.reach[f, arm] and fruit_available(s.fruit_i, s.appear, s.reach.shape[1], f, t)):
        return -2
    commit(s, g, f, arm, t, out)
    return -1


@njit(cache=True)
def run_plan_kernel(s: KernelState, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray, k_max: int) -> float:
    """Execute a fixed plan (one queue of (fruit, arm) per group) to the end; returns the makespan.

    Whenever group ``g`` waits for a decision (:func:`next_decision`), it takes the next
    entry of its queue whose fruit is available and reachable by the entry's arm; entries
    that are not are dropped (a fixed plan does not react to failures). A group whose queue
    runs out is finished. ``q_fruit`` and ``q_arm`` have shape ``[G, L]``; ``q_len [G]``
    gives each queue's length.
    """
    return _run_plan(s.rp, s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc, s.pos, s.need, s.drop, s.appear, s.reach,
                     s.grp_off, s.arm_group, q_fruit, q_arm, q_len, k_max)


@njit(cache=True)
def _run_plan(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
              misc: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
              reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, q_fruit: np.ndarray, q_arm: np.ndarray,
              q_len: np.ndarray, k_max: int) -> float:
    """:func:`run_plan_kernel` on the state's arrays (unpacked once: the loop reads no state field)."""
    num_groups = grp_f.shape[0]
    num_arms = reach.shape[1]
    n = pos.shape[0]
    ptr = np.zeros(num_groups, dtype=np.int64)
    out = np.zeros(OUT_PUSH0 + PUSH_STRIDE * (num_arms + num_groups))
    while misc[MI_STEPS] < k_max:
        g = _next_decision(grp_f, grp_i, fruit_i, need, drop, appear, reach, grp_off)
        if g < 0:
            break
        t = grp_f[g, GF_FREE]
        chosen = False
        while ptr[g] < q_len[g]:
            f = q_fruit[g, ptr[g]]
            a = q_arm[g, ptr[g]]
            ptr[g] += 1
            if 0 <= f < n and 0 <= a < num_arms and arm_group[a] == g and reach[f, a] \
                    and fruit_available(fruit_i, appear, num_arms, f, t):
                _commit(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, g, f, a, t, out)
                chosen = True
                break
        if not chosen:
            grp_i[g, GI_DONE] = 1
    _resolve(grp_f, grp_i, fruit_i, need, drop, num_arms, np.inf)
    return misc[MI_MAKESPAN]


@njit(cache=True)
def run_plan_from(s0: KernelState, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray, k_max: int) -> float:
    """Makespan of a plan run by :func:`run_plan_kernel` from a copy of ``s0`` (``s0`` is not changed)."""
    return _run_plan(s0.rp, s0.arm_f.copy(), s0.grp_f.copy(), s0.grp_i.copy(), s0.fruit_i.copy(), s0.misc.copy(),
                     s0.pos, s0.need, s0.drop, s0.appear, s0.reach, s0.grp_off, s0.arm_group, q_fruit, q_arm, q_len,
                     k_max)
