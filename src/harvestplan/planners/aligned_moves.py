"""Time-aligned moves between groups for the local search (:mod:`harvestplan.planners.lns_moves`), in numba.

Where both groups reach most fruits (the overlap family), the plan's quality is in which
group takes a fruit *and when*: the beams must stay ``d_z`` apart, so a fruit handed to the
other group has to go where that group is working at about the same time. A random
position in the other queue is almost always far off in time (at 100 fruits), and a near
neighbour in space may be picked at another time. These moves use the current plan's run
snapshots (:class:`harvestplan.sim.checkpoints.PlanCheckpoints`: per slot, each group's
consumed entries ``ptr`` and its next decision time, :func:`harvestplan.sim.checkpoints.slot_decision_time`) as a timeline, and move or
swap a pick to the position of another group's queue at the same estimated time:

* **aligned transfer**: a pick moves to another group that reaches its fruit, at the position
  that group reaches at the pick's time (within one entry);
* **aligned swap**: a pick swaps with the other group's pick at about the same time (within
  two entries), arms kept where they reach the new fruit.

Only the positions depend on the timeline; every candidate is still scored by the simulator.
"""

from __future__ import annotations

import numpy as np

from harvestplan.planners.queue_ops import _arm_in_group, _entry, _insert, _remove
from harvestplan.sim.checkpoints import PlanCheckpoints, slot_decision_time
from harvestplan.util.jit import krandom, njit


@njit(cache=True)
def entry_time(ck: PlanCheckpoints, g: int, i: int) -> float:
    """Estimated decision time of entry ``i`` of group ``g``'s queue (interpolated between snapshots)."""
    t_lo, p_lo = slot_decision_time(ck, 0, g), ck.ptr[0, g]
    for c in range(1, ck.meta[1]):
        p, t = ck.ptr[c, g], slot_decision_time(ck, c, g)
        if p > i:
            return t_lo + (t - t_lo) * (i - p_lo) / (p - p_lo) if p > p_lo else t_lo
        t_lo, p_lo = t, p
    return t_lo


@njit(cache=True)
def index_at(ck: PlanCheckpoints, h: int, t: float, length: int) -> int:
    """Estimated queue index group ``h`` reaches at time ``t`` (random in the tail after the last snapshot)."""
    p_lo, t_lo = ck.ptr[0, h], slot_decision_time(ck, 0, h)
    for c in range(1, ck.meta[1]):
        p, tt = ck.ptr[c, h], slot_decision_time(ck, c, h)
        if tt > t:
            if tt == t_lo:  # h decided nothing between the snapshots and t is before both (a replan's busy group)
                return min(length, p_lo)
            return min(length, p_lo + int((p - p_lo) * (t - t_lo) / (tt - t_lo) + 0.5))
        p_lo, t_lo = p, tt
    return min(length, p_lo + krandom.randint(max(1, length - p_lo + 1)))


@njit(cache=True)
def _other_group(f: int, g: int, arms: np.ndarray, count: np.ndarray, arm_group: np.ndarray) -> int:
    """A random group other than ``g`` with an arm that reaches ``f``; -1 when none."""
    k = 0
    for j in range(count[f]):
        if arm_group[arms[f, j]] != g:
            k += 1
    if k == 0:
        return -1
    r = krandom.randint(k)
    for j in range(count[f]):
        if arm_group[arms[f, j]] != g:
            if r == 0:
                return arm_group[arms[f, j]]
            r -= 1
    return -1


@njit(cache=True)
def aligned_transfer(qf, qa, ql, arms, count, arm_group, ck: PlanCheckpoints) -> bool:  # noqa: ANN001
    """Move a random pick to another group, at the position that group reaches at the pick's time."""
    if ck.meta[1] == 0:
        return False
    g, i = _entry(ql, krandom.randint(ql.sum()))
    f = qf[g, i]
    h = _other_group(f, g, arms, count, arm_group)
    if h < 0:
        return False
    b = _arm_in_group(f, h, arms, count, arm_group)
    j = index_at(ck, h, entry_time(ck, g, i), ql[h]) + krandom.randint(3) - 1
    _remove(qf, qa, ql, g, i)
    _insert(qf, qa, ql, h, max(0, min(ql[h], j)), f, b)
    return True


@njit(cache=True)
def aligned_swap(qf, qa, ql, arms, count, arm_group, reach, ck: PlanCheckpoints) -> bool:  # noqa: ANN001
    """Swap a random pick with another group's pick at about the same time (arms kept where they reach)."""
    if ck.meta[1] == 0:
        return False
    g, i = _entry(ql, krandom.randint(ql.sum()))
    f = qf[g, i]
    h = _other_group(f, g, arms, count, arm_group)
    if h < 0 or ql[h] == 0:
        return False
    j = max(0, min(ql[h] - 1, index_at(ck, h, entry_time(ck, g, i), ql[h]) + krandom.randint(5) - 2))
    f2 = qf[h, j]
    a1 = qa[g, i] if reach[f2, qa[g, i]] else _arm_in_group(f2, g, arms, count, arm_group)
    if a1 < 0:
        return False
    b = qa[h, j] if reach[f, qa[h, j]] else _arm_in_group(f, h, arms, count, arm_group)
    qf[g, i], qa[g, i] = f2, a1
    qf[h, j], qa[h, j] = f, b
    return True
