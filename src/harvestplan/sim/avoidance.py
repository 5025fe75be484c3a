"""Waits and avoidance of one pick: the coupling rules of MODEL.md sec. 4, part of the kernel (:mod:`harvestplan.sim.core`).

Before a pick starts, its arm waits for itself and its beam; siblings in the way along x and
neighbouring beams in the way along z are pushed aside (chain avoidance) once they may move,
and waited for while they may not; a beam whose committed motion could come closer than
``d_z`` is waited for. :func:`_earliest_start` collects those waits (the binding one is the
wait cause) and the pushes, into the commit's output vector (layout ``OUT_*``);
:func:`_apply_pushes` commits the pushes. One chain rule serves all four directions
(:func:`_push_chain`).
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.state import (
    AF_AVAIL,
    AF_MOVE_OK,
    AF_X,
    AF_X_PREV,
    EPS,
    GF_HELD,
    GF_MOTION_END,
    GF_OLD_END,
    GF_Z,
    GF_Z_HI,
    GF_Z_LO,
    GF_Z_PREV,
    RP_AX,
    RP_AZ,
    RP_DX,
    RP_DZ,
    RP_VX,
    RP_VZ,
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



@njit(cache=True, inline="always")
def _note(cause_time: float, cause: int, best_time: float, best_cause: int) -> tuple[float, int]:
    if cause_time > best_time + EPS:
        return cause_time, cause
    return best_time, best_cause


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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
