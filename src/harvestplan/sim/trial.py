"""Trial commits: what each available pick of a group would give, without changing the state.

Planners that look ahead (``greedy``, the learned features) commit many candidate picks on
a scratch copy of the state and read each pick's timing. This module does that once per
call on the state's plain arrays: the scratch arrays are copied from the state once, every
candidate is committed with :func:`harvestplan.sim.core.commit` on them, and afterwards only
the rows the commit wrote (the picking arm, its group, the pushed arms and beams, the
counters) are copied back from the state, so the scratch equals the state again before the
next candidate. The candidates' timings are exactly those of a commit on a fresh copy.

``fruit_i`` is shared with the state: the commit's in-flight flag is cleared again after
each candidate (candidates are available, so their flag was 0).
"""

from __future__ import annotations

import numpy as np

from harvestplan.sim.core import OUT_GRASP_END, OUT_NPUSH, OUT_PLACE_END, OUT_PUSH0, PUSH_ARM_X, PUSH_STRIDE, _commit
from harvestplan.sim.state import FI_INFLIGHT, KernelState, fruit_available
from harvestplan.util.jit import borrow, njit


@njit(cache=True)
def trial_picks(s: KernelState, g: int, t: float, cf: np.ndarray, ca: np.ndarray, cg: np.ndarray, cp: np.ndarray,
                out: np.ndarray) -> int:
    """Commit every available pick of group ``g`` at ``t`` on a scratch copy of ``s``; ``s`` is unchanged.

    Fills ``cf`` (fruit), ``ca`` (global arm), ``cg`` (grasp end, s) and ``cp`` (placement end,
    s) for each pick that can be made (under continuous motion a fruit may leave the arm's
    reach before it could be tracked: such picks are left out), in the order fruit, then arm.
    The buffers need ``n * A`` entries; ``out`` is a commit output vector (scratch).

    Returns:
        The number of picks written.
    """
    return _trial_picks(s.rp, s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc, s.pos, s.appear, s.reach, s.grp_off,
                        g, t, cf, ca, cg, cp, out)


@njit(cache=True)
def _trial_picks(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
                 misc: np.ndarray, pos: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray,
                 g: int, t: float, cf: np.ndarray, ca: np.ndarray, cg: np.ndarray, cp: np.ndarray,
                 out: np.ndarray) -> int:
    """:func:`trial_picks` on the state's arrays."""
    return _trial_scratch(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, appear, reach, grp_off, g, t, cf, ca, cg, cp,
                          out, arm_f.copy(), grp_f.copy(), grp_i.copy(), misc.copy())


@njit(cache=True)
def _trial_scratch(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
                   misc: np.ndarray, pos: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray,
                   g: int, t: float, cf: np.ndarray, ca: np.ndarray, cg: np.ndarray, cp: np.ndarray, out: np.ndarray,
                   s_arm: np.ndarray, s_grp: np.ndarray, s_gi: np.ndarray, s_misc: np.ndarray) -> int:
    """:func:`_trial_loop` on :func:`harvestplan.util.jit.borrow`'s views of the arguments (the scratch copies too).

    The views live only during this call, whose caller holds the arrays (the scratch copies are
    its call's temporaries): the same data without reference counting (docs/benchmarks.md, issue 10,
    session 9).
    """
    b = borrow
    return _trial_loop(b(rp), b(arm_f), b(grp_f), b(grp_i), b(fruit_i), b(misc), b(pos), b(appear), b(reach),
                       b(grp_off), g, t, b(cf), b(ca), b(cg), b(cp), b(out), b(s_arm), b(s_grp), b(s_gi), b(s_misc))


@njit(cache=True)
def _trial_loop(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
                misc: np.ndarray, pos: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray,
                g: int, t: float, cf: np.ndarray, ca: np.ndarray, cg: np.ndarray, cp: np.ndarray, out: np.ndarray,
                s_arm: np.ndarray, s_grp: np.ndarray, s_gi: np.ndarray, s_misc: np.ndarray) -> int:
    """The loop of :func:`_trial_picks` on scratch copies ``s_arm .. s_misc`` of the dynamic fields (equal to them)."""
    num_arms = reach.shape[1]
    lo, hi = grp_off[g], grp_off[g + 1]
    k = 0
    for f in range(fruit_i.shape[0]):
        if not fruit_available(fruit_i, appear, num_arms, f, t):
            continue
        for a in range(lo, hi):
            if not reach[f, a]:
                continue
            _commit(rp, s_arm, s_grp, s_gi, fruit_i, s_misc, pos, grp_off, g, f, a, t, out)
            fruit_i[f, FI_INFLIGHT] = 0
            _restore(arm_f, grp_f, grp_i, misc, s_arm, s_grp, s_gi, s_misc, g, a, out)
            if out[OUT_GRASP_END] == np.inf:
                continue  # continuous motion: the fruit leaves this arm's reach before it could be tracked
            cf[k], ca[k], cg[k], cp[k] = f, a, out[OUT_GRASP_END], out[OUT_PLACE_END]
            k += 1
    return k


@njit(cache=True, inline="always")
def _restore(arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, misc: np.ndarray, s_arm: np.ndarray,
             s_grp: np.ndarray, s_gi: np.ndarray, s_misc: np.ndarray, g: int, a: int, out: np.ndarray) -> None:
    """Copy back into the scratch arrays the rows a commit of arm ``a`` of group ``g`` wrote (``out``'s pushes)."""
    _copy_row(s_arm, arm_f, a)
    _copy_row(s_grp, grp_f, g)
    _copy_row(s_gi, grp_i, g)
    for i in range(misc.shape[0]):
        s_misc[i] = misc[i]
    for i in range(int(out[OUT_NPUSH])):
        k = OUT_PUSH0 + PUSH_STRIDE * i
        if out[k] == PUSH_ARM_X:
            _copy_row(s_arm, arm_f, int(out[k + 1]))
        else:
            _copy_row(s_grp, grp_f, int(out[k + 1]))


@njit(cache=True, inline="always")
def _copy_row(dst: np.ndarray, src: np.ndarray, i: int) -> None:
    """``dst[i] = src[i]`` as a plain loop (a short row: cheaper than a slice assignment)."""
    for j in range(src.shape[1]):
        dst[i, j] = src[i, j]
