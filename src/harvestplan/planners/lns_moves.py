"""The moves of the simulator-in-the-loop local search (:mod:`harvestplan.planners.lns`), in numba.

Each move edits a kernel-form plan (``qf, qa [G, L]``, ``ql [G]``) in place:

* **relocate** (remove and reinsert): one pick moves to a random position of any queue,
  with a random arm that can reach the fruit (between arms, between groups);
* **swap**: two picks exchange places (arms are kept when they reach the new fruit);
* **2-opt**: a segment of one queue is reversed;
* **arm change**: one pick moves to another arm of its group;
* **or-opt**: a segment of 1-3 picks moves elsewhere in its queue;
* **destroy and repair** (large neighbourhood): 2-4 picks close to a random one are
  removed and reinserted one by one, each at the best of a few sampled (arm, position)
  pairs, half of them next to a near neighbour;
* **near relocate** and **near swap**: a pick moves next to, or swaps with, one of the 8
  (16 on large plans, :class:`harvestplan.planners.lns.LNSParams`) fruits quickest to approach from its fruit (:func:`harvestplan.planners.queue_ops.near_table`);
  these keep large scenes improving, where a random position is almost always worse.
* **aligned transfer** and **aligned swap** (:mod:`harvestplan.planners.aligned_moves`): a pick
  moves to, or swaps with, another group's queue at the position that group reaches at the
  pick's time in the current plan's run (read from its snapshots); drawn on large scenes, in
  proportion to the share of fruits both groups reach (:func:`harvestplan.planners.move_weights.scene_prior`).

Every evaluation goes through :func:`score`: the simulator's own run of a fixed plan, resumed
from the latest snapshot of the current plan's run before the first changed entry
(:mod:`harvestplan.sim.checkpoints`), which gives the makespan of a run from the start.
"""

from __future__ import annotations

import numpy as np

from harvestplan.planners.aligned_moves import aligned_swap, aligned_transfer
from harvestplan.planners.queue_ops import (
    _arm_in_group,
    _entry,
    _insert,
    _random_arm,
    _remove,
    locate,
    near_relocate,
    near_swap,
)
from harvestplan.sim.checkpoints import first_changes, latest_valid
from harvestplan.sim.plan_run import run_plan_resume_in
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import krandom, njit

NUM_MOVES = 10
# prior weights of relocate, swap, 2-opt, arm change, or-opt, destroy-repair, near relocate, near swap,
# aligned transfer, aligned swap: on the tuning scenes the swaps gained the most per evaluation at 100-200
# fruits, destroy-repair the least (it makes about 18 evaluations a move); docs/benchmarks.md, issue 10, session 5.
# The aligned moves' weights are further scaled per scene (move_weights.scene_prior: the share of shared fruits, and
# none on small scenes); docs/benchmarks.md, issue 10, session 7
MOVE_PRIOR = (1.0, 3.0, 1.0, 1.0, 1.0, 0.5, 1.0, 3.0, 3.0, 3.0)
ALIGNED_KINDS = (8, 9)
REPAIR_SAMPLES = 6


@njit(cache=True)
def _swap(qf, qa, ql, arms, count, arm_group, reach) -> bool:  # noqa: ANN001
    total = ql.sum()
    g1, i1 = _entry(ql, krandom.randint(total))
    g2, i2 = _entry(ql, krandom.randint(total))
    f1, f2 = qf[g1, i1], qf[g2, i2]
    a1 = qa[g1, i1] if reach[f2, qa[g1, i1]] else _arm_in_group(f2, g1, arms, count, arm_group)
    a2 = qa[g2, i2] if reach[f1, qa[g2, i2]] else _arm_in_group(f1, g2, arms, count, arm_group)
    if a1 < 0 or a2 < 0 or f1 == f2:
        return False
    qf[g1, i1], qa[g1, i1] = f2, a1
    qf[g2, i2], qa[g2, i2] = f1, a2
    return True


@njit(cache=True)
def _two_opt(qf, qa, ql, or_opt: bool) -> bool:  # noqa: ANN001
    g = krandom.randint(ql.shape[0])
    if ql[g] < 2:
        return False
    i, j = krandom.randint(ql[g]), krandom.randint(ql[g])
    if i == j:
        return False
    if i > j:
        i, j = j, i
    if not or_opt:
        qf[g, i:j + 1] = qf[g, i:j + 1][::-1].copy()
        qa[g, i:j + 1] = qa[g, i:j + 1][::-1].copy()
        return True
    seg = min(1 + krandom.randint(3), ql[g] - i)
    sf, sa = qf[g, i:i + seg].copy(), qa[g, i:i + seg].copy()
    for _ in range(seg):
        _remove(qf, qa, ql, g, i)
    pos = krandom.randint(ql[g] + 1)
    for s in range(seg):
        _insert(qf, qa, ql, g, pos + s, sf[s], sa[s])
    return True


@njit(cache=True)
def score(s: KernelState, k_max: int, base, qf, qa, ql, rec, work) -> tuple[float, int]:  # noqa: ANN001
    """Makespan of plan ``qf, qa, ql``, simulated from its first change against ``base`` (records into ``rec``).

    ``base = (qf, qa, ql, checkpoints)`` of the current plan (:mod:`harvestplan.sim.checkpoints`);
    ``work``: the run's state store (:func:`harvestplan.sim.plan_run.work_store`). Returns
    ``(makespan, slot resumed from)``. Same value as a run from the start, bit for bit.
    """
    bf, ba, bl, ck = base
    c = latest_valid(ck, first_changes(bf, ba, bl, qf, qa, ql))
    return run_plan_resume_in(s, ck, c, rec, qf, qa, ql, k_max, work), c


@njit(cache=True)
def _repair(qf, qa, ql, removed, num_removed, arms, count, arm_group, samples, s: KernelState, k_max: int,  # noqa: ANN001
            near, base, scratch, work) -> None:  # noqa: ANN001
    """Reinsert removed fruits one by one, each at the best of ``samples`` (arm, position) pairs.

    Half the samples are random; the other half sit next to a near neighbour of the fruit.
    """
    for r in range(num_removed):
        f = removed[r]
        best, bg, bi, ba = np.inf, -1, -1, -1
        for k in range(samples):
            a, g, i = -1, -1, -1
            if k % 2 == 1:
                f2 = near[f, krandom.randint(near.shape[1])]
                g, i = locate(qf, ql, f2) if f2 >= 0 else (-1, -1)
                a = _arm_in_group(f, g, arms, count, arm_group) if g >= 0 else -1
                i += krandom.randint(2)
            if a < 0:
                a = _random_arm(f, arms, count)
                g = arm_group[a]
                i = krandom.randint(ql[g] + 1)
            _insert(qf, qa, ql, g, i, f, a)
            ms = score(s, k_max, base, qf, qa, ql, scratch, work)[0]
            _remove(qf, qa, ql, g, i)
            if ms < best:
                best, bg, bi, ba = ms, g, i, a
        _insert(qf, qa, ql, bg, bi, f, ba)


@njit(cache=True)
def _destroy_repair(qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int, near, base,  # noqa: ANN001
                    scratch, work) -> int:  # noqa: ANN001
    pos = s.pos
    total = ql.sum()
    k = min(2 + krandom.randint(3), total)
    g0, i0 = _entry(ql, krandom.randint(total))
    f0 = qf[g0, i0]
    fr = np.empty(total, dtype=np.int64)
    dist = np.empty(total)
    j = 0
    for g in range(ql.shape[0]):
        for i in range(ql[g]):
            f = qf[g, i]
            fr[j] = f
            dist[j] = abs(pos[f, 0] - pos[f0, 0]) + abs(pos[f, 2] - pos[f0, 2]) + 0.3 * krandom.random()
            j += 1
    removed = fr[np.argsort(dist, kind="mergesort")[:k]]  # stable: compiled and interpreted break ties alike
    for r in range(k):
        for g in range(ql.shape[0]):
            for i in range(ql[g]):
                if qf[g, i] == removed[r]:
                    _remove(qf, qa, ql, g, i)
                    break
    _repair(qf, qa, ql, removed, k, arms, count, arm_group, REPAIR_SAMPLES, s, k_max, near, base, scratch, work)
    return k * REPAIR_SAMPLES


@njit(cache=True)
def move(kind: int, qf, qa, ql, arms, count, arm_group, s: KernelState, k_max: int, near, base,  # noqa: ANN001
          scratch, work) -> int:  # noqa: ANN001
    """Apply one random move of ``kind`` in place; -1 when it did nothing, else the evaluations it made.

    ``base``, ``scratch`` and ``work``: the current plan with its checkpoints, a store that records
    nothing and the runs' state store, for the evaluations a repair makes (:func:`score`).
    """
    reach = s.reach
    total = ql.sum()
    if total == 0:
        return -1
    if kind == 0 or kind == 3:
        g, i = _entry(ql, krandom.randint(total))
        f, a = qf[g, i], qa[g, i]
        if kind == 3:
            b = _arm_in_group(f, g, arms, count, arm_group)
            if b == a:
                return -1
            qa[g, i] = b
            return 0
        _remove(qf, qa, ql, g, i)
        b = _random_arm(f, arms, count)
        h = arm_group[b]
        _insert(qf, qa, ql, h, krandom.randint(ql[h] + 1), f, b)
        return 0
    if kind == 1:
        return 0 if _swap(qf, qa, ql, arms, count, arm_group, reach) else -1
    if kind == 2 or kind == 4:
        return 0 if _two_opt(qf, qa, ql, kind == 4) else -1
    if kind == 6:
        return 0 if near_relocate(qf, qa, ql, near, arms, count, arm_group) else -1
    if kind == 7:
        return 0 if near_swap(qf, qa, ql, near, reach) else -1
    if kind == 8:
        return 0 if aligned_transfer(qf, qa, ql, arms, count, arm_group, base[3]) else -1
    if kind == 9:
        return 0 if aligned_swap(qf, qa, ql, arms, count, arm_group, reach, base[3]) else -1
    return _destroy_repair(qf, qa, ql, arms, count, arm_group, s, k_max, near, base, scratch, work)


@njit(cache=True)
def draw(weights: np.ndarray) -> int:
    """A move kind drawn with probability proportional to ``weights [NUM_MOVES]`` (never one of weight 0)."""
    r = krandom.random() * weights.sum()
    last = 0
    for k in range(weights.shape[0]):
        if weights[k] > 0:
            last = k
            r -= weights[k]
            if r < 0:
                return k
    return last  # rounding left r >= 0: the last kind with a weight
