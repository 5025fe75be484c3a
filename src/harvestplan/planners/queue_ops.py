"""In-place edits of kernel-form plan queues (``qf, qa [G, L]``, ``ql [G]``) for the local searches.

Random choices use :data:`harvestplan.util.jit.krandom` (seeded by the caller of the batch: numba's
per-thread generator when compiled, a per-thread legacy ``RandomState`` drawing the same numbers
when interpreted).
"""

from __future__ import annotations

import numpy as np

from harvestplan.util.jit import krandom, njit


@njit(cache=True)
def _entry(ql: np.ndarray, k: int) -> tuple[int, int]:
    """The ``k``-th pick over all queues as (group, index)."""
    for g in range(ql.shape[0]):
        if k < ql[g]:
            return g, k
        k -= ql[g]
    return -1, -1


@njit(cache=True)
def _remove(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, g: int, i: int) -> tuple[int, int]:
    f, a = qf[g, i], qa[g, i]
    for j in range(i, ql[g] - 1):
        qf[g, j], qa[g, j] = qf[g, j + 1], qa[g, j + 1]
    ql[g] -= 1
    return f, a


@njit(cache=True)
def _insert(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, g: int, i: int, f: int, a: int) -> None:
    for j in range(ql[g], i, -1):
        qf[g, j], qa[g, j] = qf[g, j - 1], qa[g, j - 1]
    qf[g, i], qa[g, i] = f, a
    ql[g] += 1


@njit(cache=True)
def _random_arm(f: int, arms: np.ndarray, count: np.ndarray) -> int:
    return arms[f, krandom.randint(count[f])]


@njit(cache=True)
def _arm_in_group(f: int, g: int, arms: np.ndarray, count: np.ndarray, arm_group: np.ndarray) -> int:
    """A random arm of group ``g`` that reaches ``f``; -1 when none does."""
    k = 0
    for j in range(count[f]):
        if arm_group[arms[f, j]] == g:
            k += 1
    if k == 0:
        return -1
    r = krandom.randint(k)
    for j in range(count[f]):
        if arm_group[arms[f, j]] == g:
            if r == 0:
                return arms[f, j]
            r -= 1
    return -1


@njit(cache=True)
def locate(qf: np.ndarray, ql: np.ndarray, f: int) -> tuple[int, int]:
    """``(group, index)`` of fruit ``f`` in the queues; (-1, -1) when it is in none."""
    for g in range(ql.shape[0]):
        for i in range(ql[g]):
            if qf[g, i] == f:
                return g, i
    return -1, -1


@njit(cache=True)
def near_relocate(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, near: np.ndarray, arms: np.ndarray,
                  count: np.ndarray, arm_group: np.ndarray) -> bool:
    """Move a random pick next to (before or after) one of its fruit's near neighbours, any arm of that group."""
    total = ql.sum()
    g, i = _entry(ql, krandom.randint(total))
    f, a = qf[g, i], qa[g, i]
    f2 = near[f, krandom.randint(near.shape[1])]
    if f2 < 0:
        return False
    _remove(qf, qa, ql, g, i)
    h, j = locate(qf, ql, f2)
    b = _arm_in_group(f, h, arms, count, arm_group) if h >= 0 else -1
    if b < 0:
        _insert(qf, qa, ql, g, i, f, a)
        return False
    _insert(qf, qa, ql, h, j + krandom.randint(2), f, b)
    return True


@njit(cache=True)
def near_swap(qf: np.ndarray, qa: np.ndarray, ql: np.ndarray, near: np.ndarray, reach: np.ndarray) -> bool:
    """Swap a random pick with the pick of one of its fruit's near neighbours (arms kept; both must reach)."""
    total = ql.sum()
    g, i = _entry(ql, krandom.randint(total))
    f = qf[g, i]
    f2 = near[f, krandom.randint(near.shape[1])]
    if f2 < 0:
        return False
    h, j = locate(qf, ql, f2)
    if h < 0 or not reach[f2, qa[g, i]] or not reach[f, qa[h, j]]:
        return False
    qf[g, i], qf[h, j] = f2, f
    return True


def near_table(pos: np.ndarray, fruits: np.ndarray, rp_speeds: tuple[float, float], k: int = 8) -> np.ndarray:
    """``near [n, k]``: for each open fruit the ``k`` open fruits quickest to approach from it (-1 padded).

    The metric is the larger of the x and z travel at full speed (eq. 4 without ramps).
    """
    vx, vz = rp_speeds
    near = np.full((pos.shape[0], k), -1, dtype=np.int64)
    if len(fruits) < 2:
        return near
    p = pos[fruits]
    cost = np.maximum(np.abs(p[:, None, 0] - p[None, :, 0]) / vx, np.abs(p[:, None, 2] - p[None, :, 2]) / vz)
    np.fill_diagonal(cost, np.inf)
    kk = min(k, len(fruits) - 1)
    order = np.argsort(cost, axis=1, kind="stable")[:, :kk]
    near[fruits, :kk] = fruits[order]
    return near
