"""The simulator's kernel: the coupling rules of MODEL.md sec. 3-6, compiled with numba.

This module is the one place where picks are timed and conflicts between arms are resolved.
The step-by-step :class:`harvestplan.sim.simulator.Simulator` (used by the Markov game and the
online planners) and the whole-plan executor :func:`harvestplan.sim.plan_run.run_plan_kernel`
(used by search planners, tens of thousands of times) both call :func:`commit` and
:func:`resolve`, so they cannot disagree. Numba compiles it; with ``NUMBA_DISABLE_JIT=1`` the same source runs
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
from harvestplan.sim.avoidance import (  # noqa: F401 - the commit vector's layout and the wait causes, re-exported
    CAUSE_ARM_BUSY, CAUSE_BEAM_MOVING, CAUSE_NONE, CAUSE_OTHER_GROUP_AEG, CAUSE_OTHER_GROUP_MOVING,
    CAUSE_SIBLING_EXTENDED, OUT_APP_END, OUT_CAUSE, OUT_EXT_END, OUT_GRASP_END, OUT_NPUSH, OUT_PLACE_END, OUT_PUSH0,
    OUT_RET_END, OUT_START, OUT_WAIT_FROM, OUT_X0, OUT_X_INT, OUT_X_REST, OUT_Z0, PUSH_ARM_X, PUSH_BEAM_Z, PUSH_STRIDE,
    _apply_pushes, _earliest_start, _move_beam,
)
from harvestplan.sim.tracking import intercept_s
from harvestplan.sim.state import (
    AF_AVAIL, AF_MOVE_OK, AF_X, AF_X_PREV, EPS, FI_ATTEMPTS, FI_INFLIGHT, FI_STATUS, GF_FREE, GF_HELD,
    GF_Z, GI_ARM, GI_DONE, GI_FRUIT, MI_COMMITS,
    MI_MAKESPAN, MI_STEPS, RP_ARM_X0, RP_AX, RP_AY, RP_AZ, RP_TGRASP, RP_TPLACE, RP_VPLAT, RP_VX, RP_VY,
    RP_VZ, KernelState, fruit_available, is_finished,
)
from harvestplan.util.jit import njit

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


@njit(cache=True, inline="always")
def _hinted_work(fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, g: int, t: float,
                 f: int) -> bool:
    """Fruit ``f`` (a hint; -1 for none) is available at ``t`` and reachable by an arm of group ``g``."""
    if f < 0 or f >= fruit_i.shape[0] or not fruit_available(fruit_i, appear, reach.shape[1], f, t):
        return False
    for a in range(grp_off[g], grp_off[g + 1]):
        if reach[f, a]:
            return True
    return False


@njit(cache=True)
def next_decision(s: KernelState) -> int:
    """Advance to the next group that waits for a decision (Algorithm 1); -1 when none is left.

    The deciding group is the unfinished one that becomes free first; on a tie the upper
    group (lower index) decides first. A free group with nothing it can reach sleeps until
    the next attempt outcome or detection that could give it work, and is finished when no
    such event is pending.
    """
    return _next_decision(s.grp_f, s.grp_i, s.fruit_i, s.need, s.drop, s.appear, s.reach, s.grp_off,
                          np.full(s.grp_f.shape[0], -1, dtype=np.int64))


@njit(cache=True)
def _next_decision(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, need: np.ndarray, drop: np.ndarray,
                   appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, hint: np.ndarray) -> int:
    """:func:`next_decision` on the state's arrays.

    ``hint [G]``: per group, a fruit it will ask for next (-1: none known; a plan's next
    entry). When that fruit is available and reachable by the group, the group has work and the
    scan over every fruit (:func:`_group_has_work`) is skipped: the answer is the same.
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
        _resolve(grp_f, grp_i, fruit_i, need, drop, num_arms, best)
        if _hinted_work(fruit_i, appear, reach, grp_off, g, best, hint[g]) or \
                _group_has_work(fruit_i, appear, reach, grp_off, g, best):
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
    return decide_arrays(s.rp, s.pos, s.need, s.drop, s.appear, s.reach, s.grp_off, s.arm_f, s.grp_f, s.grp_i,
                         s.fruit_i, s.misc, g, f, arm, t, out, True)


@njit(cache=True)
def decide_held(s: KernelState, g: int, f: int, arm: int, t: float, out: np.ndarray) -> int:
    """:func:`decide` without advancing (an outside clock says who decides next): -1, or -2 for a pass."""
    return decide_arrays(s.rp, s.pos, s.need, s.drop, s.appear, s.reach, s.grp_off, s.arm_f, s.grp_f, s.grp_i,
                         s.fruit_i, s.misc, g, f, arm, t, out, False)


@njit(cache=True)
def decide_arrays(rp: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
                  reach: np.ndarray, grp_off: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray,
                  fruit_i: np.ndarray, misc: np.ndarray, g: int, f: int, arm: int, t: float, out: np.ndarray,
                  advance: bool) -> int:
    """:func:`decide` (``advance``) or :func:`decide_held` on the state's fields but ``arm_group``.

    The Python simulator calls this one: numba's dispatch costs about 0.3 us per array argument,
    so a call from Python passes only the fields the decision reads.
    """
    num_arms = reach.shape[1]
    if not (reach[f, arm] and fruit_available(fruit_i, appear, num_arms, f, t)):
        return -2
    _commit(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, g, f, arm, t, out)
    if not advance:
        return -1
    if out[OUT_GRASP_END] == np.inf:  # continuous motion: the arm could not track the fruit (a pass)
        return -2
    nxt = _next_decision(grp_f, grp_i, fruit_i, need, drop, appear, reach, grp_off,
                         np.full(grp_f.shape[0], -1, dtype=np.int64))
    if nxt < 0:
        _resolve(grp_f, grp_i, fruit_i, need, drop, num_arms, np.inf)
    return nxt
