"""Compiled helpers of the Markov game's hot path (the observation fill).

They only copy and rescale what the simulator holds; times come from
:func:`harvestplan.robot.kinematics.axis_time`, the joint mask is the simulator's own
:func:`harvestplan.sim.state.fill_available`. Shapes: ``n`` fruits, ``A`` arms, ``G``
groups, ``M`` arm slots per group, ``F``/``U`` features per fruit/group row.

:func:`fill_observation` is the one call per step that crosses from Python with the
kernel state; it reads the state's views once and hands arrays to the fill steps (a state
passed down every call costs more than the work).
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import state as ks
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import njit

# layout of the ``ints`` and ``scales`` vectors of fill_observation
I_INVALID, I_X0, I_M = range(3)
S_INV_N, S_INV_H, S_INV_T, S_CAP, S_X_LO, S_INV_XSPAN, S_Z_LO, S_INV_ZSPAN = range(8)


@njit(cache=True)
def fill_fruits(fr: np.ndarray, coords: np.ndarray, status: np.ndarray, appear: np.ndarray, now: float,
                invalid: int, has_late: bool) -> None:
    """Status columns (3 and the one-hot from 4) of the first ``n`` rows of ``fr [n_max, F]``.

    A fruit not yet detected at ``now`` is shown as invalid with zero coordinates.
    """
    inv_scale = 1.0 / invalid
    for f in range(status.shape[0]):
        w = status[f]
        if has_late:
            seen = ks.is_detected(appear[f], now)
            if not seen:
                w = invalid
            for c in range(3):
                fr[f, c] = coords[f, c] if seen else 0.0
        fr[f, 3] = w * inv_scale
        for c in range(invalid + 1):
            fr[f, 4 + c] = 0.0
        fr[f, 4 + w] = 1.0


@njit(cache=True)
def fill_fruit_extras(fr: np.ndarray, x0: int, pos: np.ndarray, arm_x: np.ndarray, arm_avail: np.ndarray,
                      beam_z: np.ndarray, arm_group: np.ndarray, flying: np.ndarray, rp: np.ndarray, now: float,
                      inv_t: float, cap: float) -> None:
    """Per arm a: ``fr[f, x0 + A + a]`` = (max(avail_a - now, 0) + approach time) / t_ref; in-flight flag.

    ``pos [n, 3]`` are the positions the planner sees (the observed ones).
    """
    A = arm_x.shape[0]
    vx, _, vz = ks.speeds_mps(rp)
    ax, _, az = ks.accels_mps2(rp)
    for a in range(A):
        wait = max(arm_avail[a] - now, 0.0)
        xa = arm_x[a]
        za = beam_z[arm_group[a]]
        for f in range(pos.shape[0]):
            tx = axis_time(pos[f, 0] - xa, vx, ax)
            tz = axis_time(pos[f, 2] - za, vz, az)
            fr[f, x0 + A + a] = min((wait + max(tx, tz)) * inv_t, cap)
    for f in range(pos.shape[0]):
        fr[f, x0 + 2 * A] = flying[f]


@njit(cache=True)
def fill_group_rows(gr: np.ndarray, M: int, dec: np.ndarray, deciding: int, prev_fruit: np.ndarray,
                    prev_arm: np.ndarray, op_time: np.ndarray, inv_n: float, inv_h: float, cap: float) -> None:
    """Faithful group columns of ``gr [G, U]``: previous target, its arm one-hot, operational time; and ``dec``."""
    for g in range(gr.shape[0]):
        gr[g, 0] = (prev_fruit[g] + 1) * inv_n
        for m in range(M):
            gr[g, 1 + m] = 0.0
        if prev_arm[g] >= 0:
            gr[g, 1 + prev_arm[g]] = 1.0
        gr[g, 1 + M] = min(op_time[g] * inv_h, cap)
        dec[g] = 1.0 if g == deciding else 0.0


@njit(cache=True)
def fill_group_extras(gr: np.ndarray, M: int, arm_x: np.ndarray, arm_avail: np.ndarray, beam_z: np.ndarray,
                      free: np.ndarray, grp_off: np.ndarray, now: float, x_lo: float, inv_xspan: float, z_lo: float,
                      inv_zspan: float, inv_t: float, cap: float) -> None:
    """Extra group columns: beam z, time to free, each arm slot's x and time to available."""
    for g in range(gr.shape[0]):
        gr[g, 2 + M] = (beam_z[g] - z_lo) * inv_zspan
        gr[g, 3 + M] = min(max(free[g] - now, 0.0) * inv_t, cap)
        lo, hi = grp_off[g], grp_off[g + 1]
        for m in range(M):
            a = lo + m
            if a < hi:
                gr[g, 4 + M + m] = min(max((arm_x[a] - x_lo) * inv_xspan, 0.0), 1.0)
                gr[g, 4 + 2 * M + m] = min(max(arm_avail[a] - now, 0.0) * inv_t, cap)
            else:
                gr[g, 4 + M + m] = 0.0
                gr[g, 4 + 2 * M + m] = 0.0


@njit(cache=True)
def fill_observation(s: KernelState, fr: np.ndarray, gr: np.ndarray, dec: np.ndarray, coords: np.ndarray,
                     pos: np.ndarray, deciding: int, prev_fruit: np.ndarray, prev_arm: np.ndarray,
                     op_time: np.ndarray, now: float, ints: np.ndarray, scales: np.ndarray, has_late: bool,
                     extra: bool) -> None:
    """Every per-step part of the observation (``ints``: ``I_*``, ``scales``: ``S_*`` layout)."""
    fill_observation_arrays(s.fruit_i, s.appear, s.arm_f, s.grp_f, s.arm_group, s.rp, s.grp_off, fr, gr, dec, coords,
                            pos, deciding, prev_fruit, prev_arm, op_time, now, ints, scales, has_late, extra)


@njit(cache=True)
def fill_observation_faithful(fruit_i: np.ndarray, appear: np.ndarray, fr: np.ndarray, gr: np.ndarray, dec: np.ndarray,
                              coords: np.ndarray, deciding: int, prev_fruit: np.ndarray, prev_arm: np.ndarray,
                              op_time: np.ndarray, now: float, ints: np.ndarray, scales: np.ndarray,
                              has_late: bool) -> None:
    """The paper's (faithful) part of the observation: what :func:`fill_observation_arrays` fills without extras."""
    M = ints[I_M]
    fill_fruits(fr, coords, ks.statuses_of(fruit_i), appear, now, ints[I_INVALID], has_late)
    fill_group_rows(gr, M, dec, deciding, prev_fruit, prev_arm, op_time, scales[S_INV_N], scales[S_INV_H],
                    scales[S_CAP])


@njit(cache=True)
def fill_observation_arrays(fruit_i: np.ndarray, appear: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray,
                            arm_group: np.ndarray, rp: np.ndarray, grp_off: np.ndarray, fr: np.ndarray,
                            gr: np.ndarray, dec: np.ndarray, coords: np.ndarray, pos: np.ndarray, deciding: int,
                            prev_fruit: np.ndarray, prev_arm: np.ndarray, op_time: np.ndarray, now: float,
                            ints: np.ndarray, scales: np.ndarray, has_late: bool, extra: bool) -> None:
    """:func:`fill_observation` on the seven state fields it reads (the env calls this one: numba's dispatch
    costs about 0.3 us per array argument, so a call from Python passes only those)."""
    fill_observation_faithful(fruit_i, appear, fr, gr, dec, coords, deciding, prev_fruit, prev_arm, op_time, now, ints,
                              scales, has_late)
    if extra:
        M = ints[I_M]
        arm_x, arm_avail, beam_z = ks.arm_xs_of(arm_f), ks.arm_avails_of(arm_f), ks.beam_zs_of(grp_f)
        fill_fruit_extras(fr, ints[I_X0], pos, arm_x, arm_avail, beam_z, arm_group, ks.in_flight_flags_of(fruit_i), rp,
                          now, scales[S_INV_T], scales[S_CAP])
        fill_group_extras(gr, M, arm_x, arm_avail, beam_z, ks.group_frees_of(grp_f), grp_off, now, scales[S_X_LO],
                          scales[S_INV_XSPAN], scales[S_Z_LO], scales[S_INV_ZSPAN], scales[S_INV_T], scales[S_CAP])
