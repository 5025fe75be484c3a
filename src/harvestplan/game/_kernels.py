"""Compiled helpers of the Markov game's hot path (observation fill and joint mask).

They only copy and rescale what the simulator holds; availability is the simulator's own
predicate (:func:`harvestplan.sim.state.available_mask`) and times come from
:func:`harvestplan.robot.kinematics.axis_time`. Shapes: ``n`` fruits, ``A`` arms, ``G``
groups, ``M`` arm slots per group, ``F``/``U`` features per fruit/group row.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import state as ks
from harvestplan.sim.state import KernelState


@njit(cache=True)
def fill_fruits(s: KernelState, fr: np.ndarray, coords: np.ndarray, now: float, invalid: int,
                has_late: bool) -> None:
    """Status columns (3 and the one-hot from 4) of the first ``n`` rows of ``fr [n_max, F]``.

    A fruit not yet detected at ``now`` is shown as invalid with zero coordinates.
    """
    inv_scale = 1.0 / invalid
    status, appear = ks.statuses(s), s.appear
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
def fill_fruit_extras(s: KernelState, fr: np.ndarray, x0: int, pos: np.ndarray, now: float, inv_t: float,
                      cap: float) -> None:
    """Per arm a: ``fr[f, x0 + A + a]`` = (max(avail_a - now, 0) + approach time) / t_ref; in-flight flag.

    ``pos [n, 3]`` are the positions the planner sees (the observed ones).
    """
    A = ks.num_arms(s)
    vx, _, vz = ks.speeds_mps(s.rp)
    ax, _, az = ks.accels_mps2(s.rp)
    arm_x, arm_avail, beam_z, flying = ks.arm_xs(s), ks.arm_avails_s(s), ks.beam_zs(s), ks.in_flight_flags(s)
    for a in range(A):
        wait = max(arm_avail[a] - now, 0.0)
        xa = arm_x[a]
        za = beam_z[s.arm_group[a]]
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
def fill_group_extras(s: KernelState, gr: np.ndarray, M: int, now: float, x_lo: float, inv_xspan: float,
                      z_lo: float, inv_zspan: float, inv_t: float, cap: float) -> None:
    """Extra group columns: beam z, time to free, each arm slot's x and time to available."""
    arm_x, arm_avail, beam_z, free = ks.arm_xs(s), ks.arm_avails_s(s), ks.beam_zs(s), ks.group_frees_s(s)
    for g in range(gr.shape[0]):
        gr[g, 2 + M] = (beam_z[g] - z_lo) * inv_zspan
        gr[g, 3 + M] = min(max(free[g] - now, 0.0) * inv_t, cap)
        lo, hi = s.grp_off[g], s.grp_off[g + 1]
        for m in range(M):
            a = lo + m
            if a < hi:
                gr[g, 4 + M + m] = min(max((arm_x[a] - x_lo) * inv_xspan, 0.0), 1.0)
                gr[g, 4 + 2 * M + m] = min(max(arm_avail[a] - now, 0.0) * inv_t, cap)
            else:
                gr[g, 4 + M + m] = 0.0
                gr[g, 4 + 2 * M + m] = 0.0

