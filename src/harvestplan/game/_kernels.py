"""Compiled helpers of the Markov game's hot path (observation fill and joint mask).

They only copy and rescale what the simulator holds; availability is the simulator's own
predicate (:func:`harvestplan.sim.core.is_available`) and times come from
:func:`harvestplan.robot.kinematics.axis_time`. Shapes: ``n`` fruits, ``A`` arms, ``G``
groups, ``M`` arm slots per group, ``F``/``U`` features per fruit/group row.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core


@njit(cache=True)
def joint_mask(out: np.ndarray, g: int, t: float, fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray,
               grp_off: np.ndarray) -> None:
    """``out [n_max, M]`` bool: fruit f with arm slot m of group g is available at ``t``."""
    out[:, :] = False
    num_arms = reach.shape[1]
    lo, hi = grp_off[g], grp_off[g + 1]
    for f in range(fruit_i.shape[0]):
        if core.is_available(f, t, fruit_i, appear, num_arms):
            for a in range(lo, hi):
                out[f, a - lo] = reach[f, a]


@njit(cache=True)
def fill_fruits(fr: np.ndarray, coords: np.ndarray, fruit_i: np.ndarray, appear: np.ndarray, now: float,
                invalid: int, has_late: bool) -> None:
    """Status columns (3 and the one-hot from 4) of the first ``n`` rows of ``fr [n_max, F]``.

    A fruit not yet detected at ``now`` is shown as invalid with zero coordinates.
    """
    inv_scale = 1.0 / invalid
    for f in range(fruit_i.shape[0]):
        s = fruit_i[f, core.FI_STATUS]
        if has_late:
            seen = appear[f] <= now + core.EPS
            if not seen:
                s = invalid
            for c in range(3):
                fr[f, c] = coords[f, c] if seen else 0.0
        fr[f, 3] = s * inv_scale
        for c in range(invalid + 1):
            fr[f, 4 + c] = 0.0
        fr[f, 4 + s] = 1.0


@njit(cache=True)
def fill_fruit_extras(fr: np.ndarray, x0: int, pos: np.ndarray, fruit_i: np.ndarray, arm_f: np.ndarray,
                      grp_f: np.ndarray, arm_group: np.ndarray, now: float, rp: np.ndarray, inv_t: float,
                      cap: float) -> None:
    """Per arm a: ``fr[f, x0 + A + a]`` = (max(avail_a - now, 0) + approach time) / t_ref; in-flight flag."""
    A = arm_f.shape[0]
    for a in range(A):
        wait = max(arm_f[a, core.AF_AVAIL] - now, 0.0)
        xa = arm_f[a, core.AF_X]
        za = grp_f[arm_group[a], core.GF_Z]
        for f in range(pos.shape[0]):
            tx = axis_time(pos[f, 0] - xa, rp[core.RP_VX], rp[core.RP_AX])
            tz = axis_time(pos[f, 2] - za, rp[core.RP_VZ], rp[core.RP_AZ])
            fr[f, x0 + A + a] = min((wait + max(tx, tz)) * inv_t, cap)
    for f in range(pos.shape[0]):
        fr[f, x0 + 2 * A] = fruit_i[f, core.FI_INFLIGHT]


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
def fill_group_extras(gr: np.ndarray, M: int, arm_f: np.ndarray, grp_f: np.ndarray, grp_off: np.ndarray,
                      now: float, x_lo: float, inv_xspan: float, z_lo: float, inv_zspan: float, inv_t: float,
                      cap: float) -> None:
    """Extra group columns: beam z, time to free, each arm slot's x and time to available."""
    for g in range(gr.shape[0]):
        gr[g, 2 + M] = (grp_f[g, core.GF_Z] - z_lo) * inv_zspan
        gr[g, 3 + M] = min(max(grp_f[g, core.GF_FREE] - now, 0.0) * inv_t, cap)
        lo, hi = grp_off[g], grp_off[g + 1]
        for m in range(M):
            a = lo + m
            if a < hi:
                gr[g, 4 + M + m] = min(max((arm_f[a, core.AF_X] - x_lo) * inv_xspan, 0.0), 1.0)
                gr[g, 4 + 2 * M + m] = min(max(arm_f[a, core.AF_AVAIL] - now, 0.0) * inv_t, cap)
            else:
                gr[g, 4 + M + m] = 0.0
                gr[g, 4 + 2 * M + m] = 0.0
