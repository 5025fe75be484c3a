"""Snapshots of a fixed plan's run, so that a changed plan is simulated only from its first change.

A local search scores thousands of plans that differ from the current one in a few queue
entries. The run of a fixed plan (:func:`harvestplan.sim.plan_run.run_plan_kernel`) is a sequence
of decision steps; the state before a step depends only on the queue entries consumed so
far (each group's pointer ``ptr``), and on whether a group has already found its queue empty.
So when the current plan's run is recorded every ``every`` steps (:class:`PlanCheckpoints`),
a changed plan whose first changed entry in group ``h`` is ``first[h]`` may resume from the
latest snapshot with ``ptr[h] <= first[h]`` for every group (``ptr[h] < first[h]`` where group
``h`` had run out of entries), and reaches the same makespan, bit for bit, as a run from the
start: it is the same simulator loop from the same state (tests/sim/test_checkpoints.py).

The ``next_decision`` hint (a plan's next entry) only saves a scan, never changes an answer
(:func:`harvestplan.sim.core._next_decision`), so it is not part of a snapshot.

Shapes: ``C`` snapshot slots, ``A`` arms, ``G`` groups, ``n`` fruits. Slot ``c`` holds the
state before loop step ``c * every``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from harvestplan.sim.state import GF_FREE, KernelState
from harvestplan.util.jit import borrow, borrow_flat, njit

UNCHANGED = 1 << 40  # first[h] of a group whose queue did not change


class PlanCheckpoints(NamedTuple):
    """Recorded states of one plan's run (module docstring).

    Attributes:
        arm_f, grp_f, grp_i, fruit_i, misc: ``[C, ...]`` copies of the state's dynamic fields.
        ptr: ``[C, G]`` entries each group had consumed.
        ran_out: ``[C, G]`` 1 where the group had found its queue empty (finished by the plan).
        meta: ``[3]``: the step interval ``every`` (0: record nothing), the slots filled, and 1
            when a run may resume from the slots (0: the slots are a record only, e.g. the
            current plan's timeline for the local search's time-aligned moves, and every
            candidate is simulated from the start).
    """

    arm_f: np.ndarray
    grp_f: np.ndarray
    grp_i: np.ndarray
    fruit_i: np.ndarray
    misc: np.ndarray
    ptr: np.ndarray
    ran_out: np.ndarray
    meta: np.ndarray


def new_checkpoints(s: KernelState, num_slots: int, every: int, resume: bool = True) -> PlanCheckpoints:
    """Empty snapshot store for runs from ``s`` (``every = 0`` or ``num_slots = 0``: records nothing).

    ``resume = False``: the store records, but :func:`latest_valid` never offers a slot.
    """
    c = max(0, int(num_slots))
    g = s.grp_f.shape[0]
    return PlanCheckpoints(np.zeros((c, *s.arm_f.shape)), np.zeros((c, *s.grp_f.shape)),
                           np.zeros((c, *s.grp_i.shape), dtype=np.int64),
                           np.zeros((c, *s.fruit_i.shape), dtype=np.int64), np.zeros((c, *s.misc.shape)),
                           np.zeros((c, g), dtype=np.int64), np.zeros((c, g), dtype=np.int64),
                           np.array([int(every) if c > 0 else 0, 0, int(bool(resume))], dtype=np.int64))


@njit(cache=True)
def no_record(s: KernelState) -> PlanCheckpoints:
    """Compiled: a store with no slots (a run that records nothing)."""
    g = s.grp_f.shape[0]
    return PlanCheckpoints(np.zeros((0, s.arm_f.shape[0], s.arm_f.shape[1])),
                           np.zeros((0, g, s.grp_f.shape[1])),
                           np.zeros((0, g, s.grp_i.shape[1]), dtype=np.int64),
                           np.zeros((0, s.fruit_i.shape[0], s.fruit_i.shape[1]), dtype=np.int64),
                           np.zeros((0, s.misc.shape[0])), np.zeros((0, g), dtype=np.int64),
                           np.zeros((0, g), dtype=np.int64), np.zeros(3, dtype=np.int64))


@njit(cache=True, inline="always")
def borrowed_checkpoints(ck: PlanCheckpoints) -> PlanCheckpoints:
    """``ck`` with every array a :func:`harvestplan.util.jit.borrow` view (compiled code only).

    Only for the call that received ``ck``, which must stay alive while the views are used.
    """
    b = borrow
    return PlanCheckpoints(b(ck.arm_f), b(ck.grp_f), b(ck.grp_i), b(ck.fruit_i), b(ck.misc), b(ck.ptr),
                           b(ck.ran_out), b(ck.meta))


@njit(cache=True, inline="always")
def save(ck: PlanCheckpoints, step: int, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray,
         fruit_i: np.ndarray, misc: np.ndarray, ptr: np.ndarray, ran_out: np.ndarray) -> None:
    """Record the state before loop step ``step`` when it is a multiple of ``every`` and a slot is left."""
    every = ck.meta[0]
    if every <= 0 or step % every != 0:
        return
    c = step // every
    if c >= ck.ptr.shape[0]:
        return
    put_slot(ck.arm_f, c, arm_f)
    put_slot(ck.grp_f, c, grp_f)
    put_slot(ck.grp_i, c, grp_i)
    put_slot(ck.fruit_i, c, fruit_i)
    put_slot(ck.misc, c, misc)
    put_slot(ck.ptr, c, ptr)
    put_slot(ck.ran_out, c, ran_out)
    ck.meta[1] = c + 1


@njit(cache=True, inline="always")
def put_slot(dst: np.ndarray, c: int, src: np.ndarray) -> None:
    """``dst[c] = src`` as one flat loop (C-contiguous arrays, ``src.shape == dst.shape[1:]``).

    numba compiles an array assignment ``dst[c] = src`` as a broadcasting loop that is not
    vectorised; the snapshots' copies were the executor's largest single cost after the
    reference counts (docs/benchmarks.md, issue 10, session 10).
    """
    d, s = borrow_flat(dst), borrow_flat(src)
    off = c * s.shape[0]
    for i in range(s.shape[0]):
        d[off + i] = s[i]


@njit(cache=True, inline="always")
def slot_decision_time(ck: PlanCheckpoints, c: int, g: int) -> float:
    """Group ``g``'s next decision time in slot ``c`` (it then takes entry ``ck.ptr[c, g]``)."""
    return ck.grp_f[c, g, GF_FREE]


@njit(cache=True)
def first_changes(base_f: np.ndarray, base_a: np.ndarray, base_l: np.ndarray, qf: np.ndarray, qa: np.ndarray,
                  ql: np.ndarray) -> np.ndarray:
    """``first [G]``: per group, the first queue index where plan ``qf, qa, ql`` differs from the base.

    :data:`UNCHANGED` for a group whose queue is the same.
    """
    num_groups = ql.shape[0]
    first = np.full(num_groups, UNCHANGED, dtype=np.int64)
    for h in range(num_groups):
        m = min(ql[h], base_l[h])
        for i in range(m):
            if qf[h, i] != base_f[h, i] or qa[h, i] != base_a[h, i]:
                first[h] = i
                break
        if first[h] == UNCHANGED and ql[h] != base_l[h]:
            first[h] = m
    return first


@njit(cache=True)
def latest_valid(ck: PlanCheckpoints, first: np.ndarray) -> int:
    """The latest slot a plan with first changes ``first [G]`` may resume from; -1 when none (run from the start)."""
    if ck.meta[2] == 0:
        return -1
    for c in range(ck.meta[1] - 1, -1, -1):
        ok = True
        for h in range(first.shape[0]):
            if first[h] < ck.ptr[c, h] + ck.ran_out[c, h]:
                ok = False
                break
        if ok:
            return c
    return -1


@njit(cache=True)
def adopt(base: PlanCheckpoints, rec: PlanCheckpoints, c: int) -> None:
    """Make ``base`` the record of the plan whose resumed run (from ``base``'s slot ``c``) filled ``rec``.

    Slots up to ``c`` are shared; the later ones are copied from ``rec`` (on borrowed views: the
    stores are arguments, so they outlive the call; docs/benchmarks.md, issue 10, session 10).
    """
    b = borrow
    filled = rec.meta[1]
    _copy_slots(b(base.arm_f), b(rec.arm_f), c + 1, filled)
    _copy_slots(b(base.grp_f), b(rec.grp_f), c + 1, filled)
    _copy_slots(b(base.grp_i), b(rec.grp_i), c + 1, filled)
    _copy_slots(b(base.fruit_i), b(rec.fruit_i), c + 1, filled)
    _copy_slots(b(base.misc), b(rec.misc), c + 1, filled)
    _copy_slots(b(base.ptr), b(rec.ptr), c + 1, filled)
    _copy_slots(b(base.ran_out), b(rec.ran_out), c + 1, filled)
    base.meta[1] = max(c + 1, filled)


@njit(cache=True, inline="always")
def _copy_slots(dst: np.ndarray, src: np.ndarray, lo: int, hi: int) -> None:
    """``dst[lo:hi] = src[lo:hi]`` over the flat data of two arrays of one shape (C order)."""
    d, s = borrow_flat(dst), borrow_flat(src)
    per = d.shape[0] // max(1, dst.shape[0])
    for i in range(lo * per, hi * per):
        d[i] = s[i]


@njit(cache=True, inline="always")
def copy_slot(dst: np.ndarray, i: int, src: np.ndarray, j: int) -> None:
    """``dst[i] = src[j]`` as one flat loop (C-contiguous arrays of the same slot shape)."""
    _copy_slots_at(borrow_flat(dst), i * (dst.size // max(1, dst.shape[0])), borrow_flat(src),
                   j * (src.size // max(1, src.shape[0])), src.size // max(1, src.shape[0]))


@njit(cache=True, inline="always")
def _copy_slots_at(d: np.ndarray, di: int, s: np.ndarray, si: int, num: int) -> None:
    """``d[di:di + num] = s[si:si + num]`` on flat arrays."""
    for k in range(num):
        d[di + k] = s[si + k]
