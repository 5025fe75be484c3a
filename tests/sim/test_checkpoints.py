"""Resuming a plan's run from a snapshot gives the makespan of a run from the start (sim/checkpoints.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.state import PlanningState
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene
from harvestplan.sim import checkpoints as ckp
from harvestplan.sim import plan_run

ROBOT = paper_robot()


def _state(family: str, n: int, seed: int) -> PlanningState:
    return PlanningState.from_scene(ROBOT, make_scene(ROBOT, n, np.random.default_rng(seed), family))


def _edit(rng: np.random.Generator, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> tuple[np.ndarray, ...]:
    """A random plan edit: swap two entries of a queue, move one to the other queue, or cut a queue's tail."""
    cf, ca, cl = qf.copy(), qa.copy(), ql.copy()
    g = int(rng.integers(len(cl)))
    kind = int(rng.integers(3))
    if kind == 0 and cl[g] > 1:
        i, j = rng.integers(cl[g], size=2)
        cf[g, [i, j]], ca[g, [i, j]] = cf[g, [j, i]], ca[g, [j, i]]
    elif kind == 1 and cl[g] > 0 and cf.shape[1] > cl[1 - g]:
        i, j = int(rng.integers(cl[g])), int(rng.integers(cl[1 - g] + 1))
        f, a = cf[g, i], ca[g, i]
        cf[g, i:cl[g] - 1], ca[g, i:cl[g] - 1] = cf[g, i + 1:cl[g]].copy(), ca[g, i + 1:cl[g]].copy()
        cl[g] -= 1
        h = 1 - g
        cf[h, j + 1:cl[h] + 1], ca[h, j + 1:cl[h] + 1] = cf[h, j:cl[h]].copy(), ca[h, j:cl[h]].copy()
        cf[h, j], ca[h, j] = f, a  # an arm of the other group: the run drops the entry, as a fixed plan does
        cl[h] += 1
    else:
        cl[g] = int(rng.integers(cl[g] + 1))
    return cf, ca, cl


@pytest.mark.parametrize("family", ["uniform", "clumps", "overlap"])
def test_resume_equals_full_run_on_random_edits(family: str) -> None:
    """Every edited plan, resumed from its latest valid snapshot, has the full run's makespan bit for bit."""
    state = _state(family, 40, 11)
    qf, qa, ql, ms = greedy_plan(state)
    pad = np.full((qf.shape[0], qf.shape[1] + 2), -1, dtype=np.int64)
    bf, ba = pad.copy(), pad.copy()
    bf[:, : qf.shape[1]], ba[:, : qa.shape[1]] = qf, qa
    s = state.kernel
    base, rec = ckp.new_checkpoints(s, 64, 3), ckp.new_checkpoints(s, 64, 3)
    assert plan_run.run_plan_resume(s, base, -1, base, bf, ba, ql, state.k_max) == ms
    rng = np.random.default_rng(0)
    resumed = 0
    for _ in range(150):
        cf, ca, cl = _edit(rng, bf, ba, ql)
        c = ckp.latest_valid(base, ckp.first_changes(bf, ba, ql, cf, ca, cl))
        got = plan_run.run_plan_resume(s, base, c, rec, cf, ca, cl, state.k_max)
        assert got == plan_run.run_plan_from(s, cf, ca, cl, state.k_max)
        resumed += c > 0
        if rng.random() < 0.3:  # adopt the edit as the new base, as the local search does on acceptance
            bf, ba, ql = cf, ca, cl
            ckp.adopt(base, rec, c)
    assert resumed > 20  # the snapshots were used, not only runs from the start


def test_runs_in_a_reused_work_store_equal_fresh_runs() -> None:
    """run_plan_resume_in, reusing one work store for every candidate, gives run_plan_resume's makespans and records."""
    state = _state("overlap", 30, 5)
    qf, qa, ql, ms = greedy_plan(state)
    s = state.kernel
    base, rec, rec2 = (ckp.new_checkpoints(s, 32, 2) for _ in range(3))
    work = plan_run.work_store(s)
    assert plan_run.run_plan_resume_in(s, base, -1, base, qf, qa, ql, state.k_max, work) == ms
    rng = np.random.default_rng(1)
    for _ in range(60):
        cf, ca, cl = _edit(rng, qf, qa, ql)
        c = ckp.latest_valid(base, ckp.first_changes(qf, qa, ql, cf, ca, cl))
        got = plan_run.run_plan_resume_in(s, base, c, rec, cf, ca, cl, state.k_max, work)
        assert got == plan_run.run_plan_resume(s, base, c, rec2, cf, ca, cl, state.k_max)
        assert all(np.array_equal(x, y) for x, y in zip(rec, rec2, strict=True))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 9), cut=st.integers(0, 9))
def test_resume_after_queue_ran_out(seed: int, n: int, cut: int) -> None:
    """A group that found its queue empty is not resumed past when the edit appends to that queue."""
    state = _state("overlap", n, seed)
    qf, qa, ql, ms = greedy_plan(state)
    cap = int(ql.sum()) + 1
    bf, ba = np.full((2, cap), -1, dtype=np.int64), np.full((2, cap), -1, dtype=np.int64)
    bf[:, : qf.shape[1]], ba[:, : qa.shape[1]] = qf, qa
    bl = ql.copy()
    g = int(np.argmax(bl))
    moved = min(cut, int(bl[g]))  # g's queue loses its tail, so g runs out early
    tail_f, tail_a = bf[g, bl[g] - moved: bl[g]].copy(), ba[g, bl[g] - moved: bl[g]].copy()
    bl[g] -= moved
    s = state.kernel
    base, rec = ckp.new_checkpoints(s, 32, 1), ckp.new_checkpoints(s, 32, 1)
    plan_run.run_plan_resume(s, base, -1, base, bf, ba, bl, state.k_max)
    cf, ca, cl = bf.copy(), ba.copy(), bl.copy()
    for k in range(moved):  # append g's old tail back to g (after it had run out)
        cf[g, cl[g]], ca[g, cl[g]] = tail_f[k], tail_a[k]
        cl[g] += 1
    c = ckp.latest_valid(base, ckp.first_changes(bf, ba, bl, cf, ca, cl))
    assert plan_run.run_plan_resume(s, base, c, rec, cf, ca, cl, state.k_max) == plan_run.run_plan_from(s, cf, ca, cl, state.k_max)


def test_first_changes_reports_each_group() -> None:
    """The first differing index per group; a changed length counts from the shorter queue's end."""
    bf = np.array([[1, 2, 3, -1], [4, 5, -1, -1]])
    ba = np.zeros_like(bf)
    bl = np.array([3, 2])
    qf = bf.copy()
    qf[0, 1] = 9
    ql = np.array([3, 1])
    first = ckp.first_changes(bf, ba, bl, qf, ba, ql)
    assert first.tolist() == [1, 1]
    assert ckp.first_changes(bf, ba, bl, bf, ba, bl).tolist() == [ckp.UNCHANGED, ckp.UNCHANGED]
