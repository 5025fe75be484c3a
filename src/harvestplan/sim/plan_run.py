"""The whole-plan executor: a fixed plan (one queue of picks per group) run on the kernel.

Search planners evaluate tens of thousands of candidate plans with these functions. They take
every decision through :mod:`harvestplan.sim.core` (:func:`~harvestplan.sim.core._next_decision`,
:func:`~harvestplan.sim.core._commit`, :func:`~harvestplan.sim.core._resolve`), the same rules the
step-by-step simulator uses, so a plan's makespan here is the one the simulator gives. Runs can
record snapshots and resume from them (:mod:`harvestplan.sim.checkpoints`).
"""

from __future__ import annotations

import numpy as np

from harvestplan.sim.checkpoints import PlanCheckpoints, copy_slot, no_record, put_slot, save
from harvestplan.sim.core import OUT_PUSH0, PUSH_STRIDE, _commit, _next_decision, _resolve
from harvestplan.sim.state import GF_FREE, GI_DONE, MI_MAKESPAN, MI_STEPS, KernelState, fruit_available
from harvestplan.util.jit import borrow, njit


@njit(cache=True)
def run_plan_kernel(s: KernelState, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray, k_max: int) -> float:
    """Execute a fixed plan (one queue of (fruit, arm) per group) to the end; returns the makespan.

    Whenever group ``g`` waits for a decision (:func:`next_decision`), it takes the next
    entry of its queue whose fruit is available and reachable by the entry's arm; entries
    that are not are dropped (a fixed plan does not react to failures). A group whose queue
    runs out is finished. ``q_fruit`` and ``q_arm`` have shape ``[G, L]``; ``q_len [G]``
    gives each queue's length.
    """
    num_groups = s.grp_f.shape[0]
    return _run_plan(s.rp, s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc, s.pos, s.need, s.drop, s.appear, s.reach,
                     s.grp_off, s.arm_group, q_fruit, q_arm, q_len, k_max, np.zeros(num_groups, dtype=np.int64),
                     np.zeros(num_groups, dtype=np.int64), 0, no_record(s))


@njit(cache=True)
def _run_plan(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
              misc: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
              reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, q_fruit: np.ndarray, q_arm: np.ndarray,
              q_len: np.ndarray, k_max: int, ptr: np.ndarray, ran_out: np.ndarray, step: int,
              rec: PlanCheckpoints) -> float:
    """:func:`run_plan_kernel` on the state's arrays (unpacked once: the loop reads no state field).

    ``ptr [G]`` (entries consumed), ``ran_out [G]`` and ``step`` (loop steps made) say where the
    run stands (zeros: the start); ``rec`` records snapshots (:mod:`harvestplan.sim.checkpoints`).
    The loop runs on :func:`harvestplan.util.jit.borrow`'s views of every array (alive for this
    call): the same data without reference counting, which took about 90 % of its time.
    """
    num_groups, num_arms = grp_f.shape[0], reach.shape[1]
    return _run_views(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, need, drop, appear, reach, grp_off, arm_group,
                      q_fruit, q_arm, q_len, k_max, ptr, ran_out, step, rec, np.empty(num_groups, dtype=np.int64),
                      np.zeros(OUT_PUSH0 + PUSH_STRIDE * (num_arms + num_groups)))


@njit(cache=True)
def _run_views(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
               misc: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
               reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, q_fruit: np.ndarray, q_arm: np.ndarray,
               q_len: np.ndarray, k_max: int, ptr: np.ndarray, ran_out: np.ndarray, step: int, rec: PlanCheckpoints,
               hint: np.ndarray, out: np.ndarray) -> float:
    """:func:`_plan_loop` on borrowed views of every argument, the loop's scratch ``hint`` and ``out`` too.

    The scratch arrays are temporaries of the caller's call, so they outlive this one. Made inside
    the loop, they were the last reference-counted arrays of a step (about a quarter of an LNS
    iteration's time went to their counts; docs/benchmarks.md, issue 10, session 10).
    """
    b = borrow
    view = PlanCheckpoints(b(rec.arm_f), b(rec.grp_f), b(rec.grp_i), b(rec.fruit_i), b(rec.misc), b(rec.ptr),
                           b(rec.ran_out), b(rec.meta))
    return _plan_loop(b(rp), b(arm_f), b(grp_f), b(grp_i), b(fruit_i), b(misc), b(pos), b(need), b(drop), b(appear),
                      b(reach), b(grp_off), b(arm_group), b(q_fruit), b(q_arm), b(q_len), k_max, b(ptr), b(ran_out),
                      step, view, b(hint), b(out))


@njit(cache=True)
def _plan_loop(rp: np.ndarray, arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray,
               misc: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
               reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, q_fruit: np.ndarray, q_arm: np.ndarray,
               q_len: np.ndarray, k_max: int, ptr: np.ndarray, ran_out: np.ndarray, step: int,
               rec: PlanCheckpoints, hint: np.ndarray, out: np.ndarray) -> float:
    """The loop of :func:`_run_plan` (same arguments; ``hint [G]`` and ``out``, a zeroed commit output: scratch)."""
    num_groups = grp_f.shape[0]
    num_arms = reach.shape[1]
    n = pos.shape[0]
    for h in range(num_groups):  # each group's next queue entry (saves a scan when it is open)
        hint[h] = q_fruit[h, ptr[h]] if ptr[h] < q_len[h] else -1
    while misc[MI_STEPS] < k_max:
        save(rec, step, arm_f, grp_f, grp_i, fruit_i, misc, ptr, ran_out)
        step += 1
        g = _next_decision(grp_f, grp_i, fruit_i, need, drop, appear, reach, grp_off, hint)
        if g < 0:
            break
        t = grp_f[g, GF_FREE]
        chosen = False
        while ptr[g] < q_len[g]:
            f = q_fruit[g, ptr[g]]
            a = q_arm[g, ptr[g]]
            ptr[g] += 1
            if 0 <= f < n and 0 <= a < num_arms and arm_group[a] == g and reach[f, a] \
                    and fruit_available(fruit_i, appear, num_arms, f, t):
                _commit(rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, g, f, a, t, out)
                chosen = True
                break
        hint[g] = q_fruit[g, ptr[g]] if ptr[g] < q_len[g] else -1
        if not chosen:
            grp_i[g, GI_DONE] = 1
            ran_out[g] = 1
    _resolve(grp_f, grp_i, fruit_i, need, drop, num_arms, np.inf)
    return misc[MI_MAKESPAN]


@njit(cache=True)
def run_plan_from(s0: KernelState, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray, k_max: int) -> float:
    """Makespan of a plan run by :func:`run_plan_kernel` from a copy of ``s0`` (``s0`` is not changed)."""
    num_groups = s0.grp_f.shape[0]
    return _run_plan(s0.rp, s0.arm_f.copy(), s0.grp_f.copy(), s0.grp_i.copy(), s0.fruit_i.copy(), s0.misc.copy(),
                     s0.pos, s0.need, s0.drop, s0.appear, s0.reach, s0.grp_off, s0.arm_group, q_fruit, q_arm, q_len,
                     k_max, np.zeros(num_groups, dtype=np.int64), np.zeros(num_groups, dtype=np.int64), 0,
                     no_record(s0))


@njit(cache=True)
def run_plan_resume(s0: KernelState, base: PlanCheckpoints, c: int, rec: PlanCheckpoints, q_fruit: np.ndarray,
                    q_arm: np.ndarray, q_len: np.ndarray, k_max: int) -> float:
    """:func:`run_plan_from`, resumed from slot ``c`` of ``base`` (-1: from ``s0``); records into ``rec``.

    ``c`` must be valid for the plan (:func:`harvestplan.sim.checkpoints.latest_valid`); the
    makespan is then the one of a run from the start, bit for bit.
    """
    return run_plan_resume_in(s0, base, c, rec, q_fruit, q_arm, q_len, k_max, work_store(s0))


@njit(cache=True)
def work_store(s: KernelState) -> PlanCheckpoints:
    """A one-slot store whose slot 0 :func:`run_plan_resume_in` runs in (a search makes one and reuses it)."""
    g = s.grp_f.shape[0]
    return PlanCheckpoints(np.zeros((1, *s.arm_f.shape)), np.zeros((1, *s.grp_f.shape)),
                           np.zeros((1, *s.grp_i.shape), dtype=np.int64),
                           np.zeros((1, *s.fruit_i.shape), dtype=np.int64), np.zeros((1, *s.misc.shape)),
                           np.zeros((1, g), dtype=np.int64), np.zeros((1, g), dtype=np.int64),
                           np.zeros(3, dtype=np.int64))


@njit(cache=True)
def run_plan_resume_in(s0: KernelState, base: PlanCheckpoints, c: int, rec: PlanCheckpoints, q_fruit: np.ndarray,
                       q_arm: np.ndarray, q_len: np.ndarray, k_max: int, work: PlanCheckpoints) -> float:
    """:func:`run_plan_resume` on slot 0 of ``work`` (:func:`work_store`) instead of fresh copies.

    The start state (``s0``'s dynamic fields, or slot ``c`` of ``base``) is copied into the work
    slot and the run changes it there: the same values as the copies the run would make, without
    seven allocations per run (docs/benchmarks.md, issue 10, session 10).
    """
    rec.meta[1] = 0
    if c < 0:
        put_slot(work.arm_f, 0, s0.arm_f)
        put_slot(work.grp_f, 0, s0.grp_f)
        put_slot(work.grp_i, 0, s0.grp_i)
        put_slot(work.fruit_i, 0, s0.fruit_i)
        put_slot(work.misc, 0, s0.misc)
        work.ptr[0] = 0
        work.ran_out[0] = 0
        step = 0
    else:
        copy_slot(work.arm_f, 0, base.arm_f, c)
        copy_slot(work.grp_f, 0, base.grp_f, c)
        copy_slot(work.grp_i, 0, base.grp_i, c)
        copy_slot(work.fruit_i, 0, base.fruit_i, c)
        copy_slot(work.misc, 0, base.misc, c)
        copy_slot(work.ptr, 0, base.ptr, c)
        copy_slot(work.ran_out, 0, base.ran_out, c)
        step = c * base.meta[0]
    return _run_plan(s0.rp, work.arm_f[0], work.grp_f[0], work.grp_i[0], work.fruit_i[0], work.misc[0], s0.pos,
                     s0.need, s0.drop, s0.appear, s0.reach, s0.grp_off, s0.arm_group, q_fruit, q_arm, q_len, k_max,
                     work.ptr[0], work.ran_out[0], step, rec)
