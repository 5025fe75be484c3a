"""The simulator's kernel: the coupling rules of MODEL.md sec. 3-6, compiled with numba.

This module is the one place where picks are timed and conflicts between arms are resolved.
The step-by-step :class:`harvestplan.sim.simulator.Simulator` (used by the Markov game and the
online planners) and the whole-plan executor :func:`run_plan_kernel` (used by search
planners, tens of thousands of times) both call :func:`commit` and :func:`resolve`,
so they cannot disagree. Numba compiles it; with ``NUMBA_DISABLE_JIT=1`` the same source runs
as plain Python (the readable reference path that tests compare against).

State is a handful of arrays (shapes use ``A`` arms, ``G`` groups, ``n`` fruits):

* ``arm_f [A, 4]``: x (resting position after all committed motion), ``move_ok`` (time
  from which the arm is retracted and at rest, so it may be pushed along x), ``avail``
  (time from which it may start a new approach: its placement or push has ended), x at the
  start of its last motion.
* ``grp_f [G, 8]``: z (resting height), ``held`` (end of the grasp of the group's current
  AEG: the beam is held from the decision until then), ``motion_end`` (end of the beam's
  last committed motion), ``free`` (time the group next becomes free to decide), z at the
  start of its last motion; then the lowest and highest z swept by the beam's *earlier*
  motions that were still pending when the last one was committed, and the end of those
  (a beam can hold several future motions: its own approach that waits, and a push that a
  later decision scheduled after it).
* ``grp_i [G, 3]``: fruit in flight (-1 if none), arm of that attempt, finished flag.
* ``fruit_i [n, 3]``: status code, attempts made, in-flight flag.
* ``misc [4]``: makespan (end of the last placement or motion), decision steps, commits.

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
from numba import njit

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.tracking import intercept_s

# robot parameter vector rp
RP_VX, RP_VY, RP_VZ, RP_AX, RP_AY, RP_AZ, RP_DX, RP_DZ, RP_TGRASP, RP_TPLACE = range(10)
# continuous platform motion only (rp longer than 10): platform speed, then each arm's x range
RP_VPLAT, RP_ARM_X0 = 10, 11
# arm_f columns
AF_X, AF_MOVE_OK, AF_AVAIL, AF_X_PREV = range(4)
# grp_f columns
GF_Z, GF_HELD, GF_MOTION_END, GF_FREE, GF_Z_PREV, GF_Z_LO, GF_Z_HI, GF_OLD_END = range(8)
# grp_i columns
GI_FRUIT, GI_ARM, GI_DONE = range(3)
# fruit_i columns
FI_STATUS, FI_ATTEMPTS, FI_INFLIGHT = range(3)
# misc entries
MI_MAKESPAN, MI_STEPS, MI_COMMITS = range(3)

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
OUT_X_INT, OUT_X_REST = 11, 12  # x at the approach's end, x after tracking (= fruit x when stationary)
OUT_PUSH0 = 13
PUSH_STRIDE = 5  # kind (0 arm x, 1 beam z), id, p0, p1, duration

EPS = 1e-9


def out_size(num_arms: int, num_groups: int) -> int:
    """Length of the commit output vector for a robot of this size."""
    return OUT_PUSH0 + PUSH_STRIDE * (num_arms + num_groups)


@njit(cache=True)
def is_terminal_status(status: int, num_arms: int) -> bool:
    """Picked (1..A) or invalid (2A+1): nothing more to do for this fruit."""
    return (1 <= status <= num_arms) or status == 2 * num_arms + 1


@njit(cache=True)
def is_available(f: int, t: float, fruit_i: np.ndarray, appear: np.ndarray, num_arms: int) -> bool:
    """A fruit may be assigned: not picked, not invalid, not being attempted, already detected."""
    return (
        not is_terminal_status(fruit_i[f, FI_STATUS], num_arms)
        and fruit_i[f, FI_INFLIGHT] == 0
        and appear[f] <= t + EPS
    )


@njit(cache=True)
def group_has_work(g: int, t: float, fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray) -> bool:
    """Some available fruit is reachable by an arm of group ``g`` at time ``t``."""
    num_arms = reach.shape[1]
    for f in range(fruit_i.shape[0]):
        if is_available(f, t, fruit_i, appear, num_arms):
            for a in range(grp_off[g], grp_off[g + 1]):
                if reach[f, a]:
                    return True
    return False


@njit(cache=True)
def resolve(t: float, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, need: np.ndarray,
            drop: np.ndarray, num_arms: int) -> None:
    """Apply the outcome of every attempt whose grasp ended by ``t`` (MODEL.md sec. 6).

    Status codes (the paper's w, generalised to ``A`` arms): ``1 + arm`` picked,
    ``1 + A + arm`` failed (still on the tree), ``2A + 1`` invalid (here: dropped).
    """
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
def expire(t: float, fruit_i: np.ndarray, leave: np.ndarray, status_invalid: int) -> None:
    """Continuous motion: fruits no arm can track any more (``leave [n]`` < ``t``) become invalid (missed)."""
    num_arms = (status_invalid - 1) // 2
    for f in range(fruit_i.shape[0]):
        if leave[f] < t - EPS and fruit_i[f, FI_INFLIGHT] == 0 and not is_terminal_status(fruit_i[f, FI_STATUS], num_arms):
            fruit_i[f, FI_STATUS] = status_invalid


@njit(cache=True)
def _pending_wake(g: int, t: float, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
                  appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray) -> float:
    """Earliest later time at which group ``g`` could get work: an outcome or a new detection."""
    wake = np.inf
    for h in range(grp_f.shape[0]):
        if grp_i[h, GI_FRUIT] >= 0 and grp_f[h, GF_HELD] > t + EPS:
            wake = min(wake, grp_f[h, GF_HELD])
    num_arms = reach.shape[1]
    for f in range(fruit_i.shape[0]):
        if appear[f] > t + EPS and appear[f] < wake and not is_terminal_status(fruit_i[f, FI_STATUS], num_arms):
            for a in range(grp_off[g], grp_off[g + 1]):
                if reach[f, a]:
                    wake = appear[f]
                    break
    return wake


@njit(cache=True)
def next_decision(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, need: np.ndarray, drop: np.ndarray,
                  appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray) -> int:
    """Advance to the next group that waits for a decision (Algorithm 1); -1 when none is left.

    The deciding group is the unfinished one that becomes free first; on a tie the upper
    group (lower index) decides first. A free group with nothing it can reach sleeps until
    the next attempt outcome or detection that could give it work, and is finished when no
    such event is pending.
    """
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
        resolve(best, grp_f, grp_i, fruit_i, need, drop, num_arms)
        if group_has_work(g, best, fruit_i, appear, reach, grp_off):
            return g
        wake = _pending_wake(g, best, grp_f, grp_i, fruit_i, appear, reach, grp_off)
        if wake == np.inf:
            grp_i[g, GI_DONE] = 1
        else:
            grp_f[g, GF_FREE] = wake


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
def _earliest_start(g: int, arm: int, t: float, x_right: float, x_left: float, fz: float, floor: float,
                    floor_cause: int, rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_off: np.ndarray,
                    out: np.ndarray) -> tuple[float, int, int]:
    """Earliest start of a pick, its binding wait cause and the avoidance pushes (into ``out``).

    The picking arm sweeps ``[x_left, x_right]`` along x (both the fruit's x when stationary;
    the tracking sweep under continuous motion) and its beam goes to ``fz``; the start is at
    least ``floor``. Returns ``(start, cause, npush)``.
    """
    dx, dz = rp[RP_DX], rp[RP_DZ]
    lo, hi = grp_off[g], grp_off[g + 1]
    num_groups = grp_f.shape[0]
    start, cause = t, CAUSE_NONE
    start, cause = _note(floor, floor_cause, start, cause)
    start, cause = _note(arm_f[arm, AF_AVAIL], CAUSE_ARM_BUSY, start, cause)
    start, cause = _note(grp_f[g, GF_MOTION_END], CAUSE_BEAM_MOVING, start, cause)

    # siblings pushed aside along x (chain), MODEL.md sec. 4
    npush = 0
    prev = x_right
    for b in range(arm + 1, hi):
        need_x = prev + dx
        if arm_f[b, AF_X] < need_x - EPS:
            start, cause = _note(arm_f[b, AF_MOVE_OK], CAUSE_SIBLING_EXTENDED, start, cause)
            k = OUT_PUSH0 + PUSH_STRIDE * npush
            out[k], out[k + 1], out[k + 2], out[k + 3] = 0.0, b, arm_f[b, AF_X], need_x
            npush += 1
            prev = need_x
        else:
            break
    prev = x_left
    for b in range(arm - 1, lo - 1, -1):
        need_x = prev - dx
        if arm_f[b, AF_X] > need_x + EPS:
            start, cause = _note(arm_f[b, AF_MOVE_OK], CAUSE_SIBLING_EXTENDED, start, cause)
            k = OUT_PUSH0 + PUSH_STRIDE * npush
            out[k], out[k + 1], out[k + 2], out[k + 3] = 0.0, b, arm_f[b, AF_X], need_x
            npush += 1
            prev = need_x
        else:
            break

    # other beams pushed along z (chain): groups above stay >= d_z higher, groups below lower
    top, top_old, top_new = g, grp_f[g, GF_Z], fz
    prev = fz
    for h in range(g - 1, -1, -1):
        need_z = prev + dz
        if grp_f[h, GF_Z] < need_z - EPS:
            start, cause = _note(max(grp_f[h, GF_HELD], grp_f[h, GF_MOTION_END]), CAUSE_OTHER_GROUP_AEG, start, cause)
            k = OUT_PUSH0 + PUSH_STRIDE * npush
            out[k], out[k + 1], out[k + 2], out[k + 3] = 1.0, h, grp_f[h, GF_Z], need_z
            npush += 1
            prev = need_z
            top, top_old, top_new = h, grp_f[h, GF_Z], need_z
        else:
            break
    bottom, bot_old, bot_new = g, grp_f[g, GF_Z], fz
    prev = fz
    for h in range(g + 1, num_groups):
        need_z = prev - dz
        if grp_f[h, GF_Z] > need_z + EPS:
            start, cause = _note(max(grp_f[h, GF_HELD], grp_f[h, GF_MOTION_END]), CAUSE_OTHER_GROUP_AEG, start, cause)
            k = OUT_PUSH0 + PUSH_STRIDE * npush
            out[k], out[k + 1], out[k + 2], out[k + 3] = 1.0, h, grp_f[h, GF_Z], need_z
            npush += 1
            prev = need_z
            bottom, bot_old, bot_new = h, grp_f[h, GF_Z], need_z
        else:
            break

    # a beam just outside the moving block whose own committed motion is not over yet: wait
    # for it when the two swept height ranges could come closer than d_z
    if top > 0:
        h = top - 1
        if grp_f[h, GF_MOTION_END] > start + EPS:
            if _swept_range(grp_f, h, start)[0] - max(top_old, top_new) < dz - EPS:
                start, cause = _note(grp_f[h, GF_MOTION_END], CAUSE_OTHER_GROUP_MOVING, start, cause)
    if bottom < num_groups - 1:
        h = bottom + 1
        if grp_f[h, GF_MOTION_END] > start + EPS:
            if min(bot_old, bot_new) - _swept_range(grp_f, h, start)[1] < dz - EPS:
                start, cause = _note(grp_f[h, GF_MOTION_END], CAUSE_OTHER_GROUP_MOVING, start, cause)

    return start, cause, npush


@njit(cache=True, inline="always")
def platform_speed(rp: np.ndarray) -> float:
    """Speed of continuous platform motion (0: the stationary model, whose ``rp`` has 10 entries)."""
    return rp[RP_VPLAT] if rp.shape[0] > RP_VPLAT else 0.0


@njit(cache=True)
def _moving_start(g: int, arm: int, t: float, fx: float, fz: float, x0: float, t_z: float, t_ext: float, v: float,
                  rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_off: np.ndarray,
                  out: np.ndarray) -> tuple[float, int, int, float, float, float]:
    """Start, cause, pushes, approach time, intercept x and x after tracking of a pick of a moving fruit.

    ``fx`` is the fruit's platform-frame x at time 0; it moves at ``-v``. The approach meets
    the fruit (:func:`harvestplan.sim.tracking.intercept_s`, not before the fruit enters the
    arm's reach); during extension and grasp the arm tracks it, sweeping ``[x_rest, x_int]``,
    and the siblings' push chains are computed from that sweep. The sweep depends on the
    start and the start on the chains' waits, so the two are iterated: the start only grows,
    through finitely many wait times, until the chains of the current sweep ask for no later
    start. ``start`` is ``inf`` when the sweep would leave the arm's reach (not feasible).
    """
    x_min = rp[RP_ARM_X0 + 2 * arm]
    x_max = rp[RP_ARM_X0 + 2 * arm + 1]
    track = v * (t_ext + rp[RP_TGRASP])
    start, cause = t, CAUSE_NONE
    npush, t_app, x_int = 0, 0.0, fx
    for _ in range(8 + 2 * (arm_f.shape[0] + grp_f.shape[0])):
        t_enter = max(0.0, (fx - x_max) / v - start)
        t_app = intercept_s(fx - v * start - x0, v, max(t_z, t_enter), rp[RP_VX], rp[RP_AX])
        x_int = fx - v * (start + t_app)
        s2, c2, npush = _earliest_start(g, arm, t, x_int, x_int - track, fz, start, cause, rp, arm_f, grp_f,
                                        grp_off, out)
        if s2 <= start + EPS:
            if x_int - track < x_min - EPS:
                return np.inf, cause, 0, t_app, x_int, x_int - track
            return start, cause, npush, t_app, x_int, x_int - track
        start, cause = s2, c2
    return np.inf, cause, 0, t_app, x_int, x_int - track


@njit(cache=True)
def commit(g: int, f: int, arm: int, t: float, rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray,
           grp_i: np.ndarray, fruit_i: np.ndarray, pos: np.ndarray, grp_off: np.ndarray, misc: np.ndarray,
           out: np.ndarray) -> None:
    """Schedule one pick of fruit ``f`` by global arm ``arm`` of group ``g``, decided at ``t``.

    The caller has checked that the fruit is available and reachable by ``arm``. Writes the
    pick's timing and every avoidance move into ``out`` (layout ``OUT_*``) and updates the
    state (``misc``: makespan, step and commit counters). The pick follows eq. 5: approach (x and beam z together, eq. 4), extension,
    grasp, retraction, placement at the retracted pose.
    """
    vx, vy, vz = rp[RP_VX], rp[RP_VY], rp[RP_VZ]
    ax, ay, az = rp[RP_AX], rp[RP_AY], rp[RP_AZ]
    fx, fy, fz = pos[f, 0], pos[f, 1], pos[f, 2]
    wait_from = max(t, arm_f[arm, AF_AVAIL])
    x0 = arm_f[arm, AF_X]
    z0 = grp_f[g, GF_Z]
    t_z = axis_time(fz - z0, vz, az)
    t_ext = axis_time(fy, vy, ay)
    v = platform_speed(rp)
    if v == 0.0:
        start, cause, npush = _earliest_start(g, arm, t, fx, fx, fz, t, CAUSE_NONE, rp, arm_f, grp_f, grp_off, out)
        t_x = axis_time(fx - x0, vx, ax)
        t_app = max(t_x, t_z)
        x_int = x_rest = fx
    else:
        start, cause, npush, t_app, x_int, x_rest = _moving_start(g, arm, t, fx, fz, x0, t_z, t_ext, v, rp, arm_f,
                                                                   grp_f, grp_off, out)
        if start == np.inf:  # the fruit leaves the arm's reach before it could be tracked: not committed
            out[OUT_GRASP_END] = np.inf
            out[OUT_NPUSH] = 0
            return

    # --- timing of the pick (eq. 3-5) ----------------------------------------------------
    app_end = start + t_app
    ext_end = app_end + t_ext
    grasp_end = ext_end + rp[RP_TGRASP]
    ret_end = grasp_end + t_ext
    place_end = ret_end + rp[RP_TPLACE]

    # --- apply avoidance moves (all start with the approach) ----------------------------
    makespan = max(misc[MI_MAKESPAN], place_end)
    for i in range(npush):
        k = OUT_PUSH0 + PUSH_STRIDE * i
        ent = int(out[k + 1])
        p0, p1 = out[k + 2], out[k + 3]
        if out[k] == 0.0:
            dur = axis_time(p1 - p0, vx, ax)
            arm_f[ent, AF_X_PREV] = p0
            arm_f[ent, AF_X] = p1
            arm_f[ent, AF_MOVE_OK] = max(arm_f[ent, AF_MOVE_OK], start + dur)
            arm_f[ent, AF_AVAIL] = max(arm_f[ent, AF_AVAIL], start + dur)
        else:
            dur = axis_time(p1 - p0, vz, az)
            _move_beam(grp_f, ent, t, p0, p1, start + dur)
        out[k + 4] = dur
        makespan = max(makespan, start + dur)

    # --- the picking arm and its beam ---------------------------------------------------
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

    out[OUT_START] = start
    out[OUT_WAIT_FROM] = wait_from
    out[OUT_CAUSE] = cause
    out[OUT_APP_END] = app_end
    out[OUT_EXT_END] = ext_end
    out[OUT_GRASP_END] = grasp_end
    out[OUT_RET_END] = ret_end
    out[OUT_PLACE_END] = place_end
    out[OUT_X0] = x0
    out[OUT_Z0] = z0
    out[OUT_NPUSH] = npush
    out[OUT_X_INT] = x_int
    out[OUT_X_REST] = x_rest
    misc[MI_MAKESPAN] = makespan
    misc[MI_STEPS] += 1
    misc[MI_COMMITS] += 1


@njit(cache=True)
def run_plan_kernel(q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray, rp: np.ndarray,
                    arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
                    pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
                    reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, misc: np.ndarray,
                    k_max: int) -> float:
    """Execute a fixed plan (one queue of (fruit, arm) per group) to the end; returns the makespan.

    Whenever group ``g`` waits for a decision (:func:`next_decision`), it takes the next
    entry of its queue whose fruit is available and reachable by the entry's arm; entries
    that are not are dropped (a fixed plan does not react to failures). A group whose queue
    runs out is finished. ``q_fruit``
    and ``q_arm`` have shape ``[G, L]``; ``q_len [G]`` gives each queue's length.
    """
    num_groups = grp_f.shape[0]
    num_arms = reach.shape[1]
    ptr = np.zeros(num_groups, dtype=np.int64)
    out = np.zeros(OUT_PUSH0 + PUSH_STRIDE * (num_arms + num_groups))
    while misc[MI_STEPS] < k_max:
        g = next_decision(grp_f, grp_i, fruit_i, need, drop, appear, reach, grp_off)
        if g < 0:
            break
        t = grp_f[g, GF_FREE]
        chosen = False
        while ptr[g] < q_len[g]:
            f = q_fruit[g, ptr[g]]
            a = q_arm[g, ptr[g]]
            ptr[g] += 1
            if 0 <= f < pos.shape[0] and 0 <= a < num_arms and arm_group[a] == g and reach[f, a] \
                    and is_available(f, t, fruit_i, appear, num_arms):
                commit(g, f, a, t, rp, arm_f, grp_f, grp_i, fruit_i, pos, grp_off, misc, out)
                chosen = True
                break
        if not chosen:
            grp_i[g, GI_DONE] = 1
    resolve(np.inf, grp_f, grp_i, fruit_i, need, drop, num_arms)
    return misc[MI_MAKESPAN]
