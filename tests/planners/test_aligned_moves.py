"""The local search's time-aligned moves between groups: the timeline they read and the plans they make."""

from __future__ import annotations

import numpy as np
import pytest

from harvestplan.planners import aligned_moves as am
from harvestplan.planners.genetic import reach_table
from harvestplan.planners.greedy import greedy_plan
from harvestplan.planners.lns import _checkpoint_stores
from harvestplan.planners.state import PlanningState
from harvestplan.robot.description import Robot
from harvestplan.scene.generators import make_scene
from harvestplan.sim.checkpoints import slot_decision_time
from harvestplan.sim.plan_run import run_plan_resume
from harvestplan.util.jit import krandom, njit


@njit(cache=False)
def _apply(kind: int, seed: int, qf, qa, ql, arms, count, arm_group, reach, ck) -> bool:  # noqa: ANN001
    krandom.seed(seed)
    if kind == 0:
        return am.aligned_transfer(qf, qa, ql, arms, count, arm_group, ck)
    return am.aligned_swap(qf, qa, ql, arms, count, arm_group, reach, ck)


def _recorded(robot: Robot, n: int, seed: int):  # noqa: ANN202
    state = PlanningState.from_scene(robot, make_scene(robot, n, np.random.default_rng(seed), "overlap"))
    qf, qa, ql, ms = greedy_plan(state)
    cap = int(ql.sum()) + 1
    bf, ba = np.full((len(ql), cap), -1, dtype=np.int64), np.full((len(ql), cap), -1, dtype=np.int64)
    bf[:, : qf.shape[1]], ba[:, : qa.shape[1]] = qf, qa
    ck, _ = _checkpoint_stores(state, cap, True)
    assert run_plan_resume(state.kernel, ck, -1, ck, bf, ba, ql, state.k_max) == ms
    return state, bf, ba, np.array(ql, dtype=np.int64), ck


def test_timeline_follows_the_snapshots(robot: Robot) -> None:
    """Entry times rise with the queue index, equal the snapshot times at their entries, and invert to the index."""
    state, _qf, _qa, ql, ck = _recorded(robot, 40, 5)
    for g in range(len(ql)):
        times = [am.entry_time(ck, g, i) for i in range(int(ql[g]))]
        assert all(b >= a - 1e-12 for a, b in zip(times, times[1:]))
        for c in range(1, int(ck.meta[1]) - 1):
            p = int(ck.ptr[c, g])
            if int(ck.ptr[c + 1, g]) > p > int(ck.ptr[c - 1, g]):  # the entry is consumed right after slot c
                assert am.entry_time(ck, g, p) == pytest.approx(slot_decision_time(ck, c, g))
                assert abs(am.index_at(ck, g, am.entry_time(ck, g, p) + 1e-9, int(ql[g])) - p) <= 1


@pytest.mark.parametrize("kind", [0, 1])
def test_aligned_moves_keep_a_valid_plan(robot: Robot, kind: int) -> None:
    """Each move keeps every fruit once, on an arm of its queue's group that reaches it; transfers change group."""
    state, qf, qa, ql, ck = _recorded(robot, 40, 6)
    fruits = state.open_fruits()
    arms, count = reach_table(state.reach, fruits)
    made = 0
    for seed in range(60):
        cf, ca, cl = qf.copy(), qa.copy(), ql.copy()
        if not _apply(kind, seed, cf, ca, cl, arms, count, state.arm_group, state.reach, ck):
            continue
        made += 1
        picks = [(g, int(cf[g, i]), int(ca[g, i])) for g in range(len(cl)) for i in range(int(cl[g]))]
        assert sorted(f for _, f, _ in picks) == sorted(int(f) for f in fruits)
        assert all(state.reach[f, a] and state.arm_group[a] == g for g, f, a in picks)
        if kind == 0:
            assert (cl != ql).any()  # a pick went to another group
        else:
            assert cl.tolist() == ql.tolist() and not np.array_equal(cf, qf)
    assert made > 15  # on an overlap scene many picks have another group that can take them


def test_scene_prior_scales_the_aligned_moves_by_shared_fruits(robot: Robot) -> None:
    """Aligned moves get weight x shared share on large scenes, none on small ones; the other kinds keep theirs."""
    from harvestplan.planners.lns import LNSParams
    from harvestplan.planners.lns_moves import ALIGNED_KINDS, MOVE_PRIOR
    from harvestplan.planners.move_weights import scene_prior

    p = LNSParams()
    for n, fam in ((70, "overlap"), (70, "uniform"), (30, "overlap")):
        state = PlanningState.from_scene(robot, make_scene(robot, n, np.random.default_rng(8), fam))
        fruits = state.open_fruits()
        groups = {int(f): {int(state.arm_group[a]) for a in np.flatnonzero(state.reach[f])} for f in fruits}
        shared = np.mean([len(g) > 1 for g in groups.values()])
        prior = scene_prior(p, state, fruits, len(fruits))
        want = shared if n >= p.aligned_min_fruits else 0.0
        assert [prior[k] for k in ALIGNED_KINDS] == pytest.approx([MOVE_PRIOR[k] * want for k in ALIGNED_KINDS])
        others = [k for k in range(len(MOVE_PRIOR)) if k not in ALIGNED_KINDS]
        assert [prior[k] for k in others] == [MOVE_PRIOR[k] for k in others]
        if n >= p.aligned_min_fruits and fam == "overlap":
            assert want > 0.5  # the overlap family: most fruits in the band both groups reach


def test_index_at_a_group_idle_between_snapshots_is_its_queue_position(robot: Robot) -> None:
    """index_at before two snapshots with the same decision time (a replan's busy group) gives the entry reached, not a division by zero."""
    from harvestplan.sim.checkpoints import new_checkpoints
    from harvestplan.sim.layout import GF_FREE

    state = PlanningState.from_scene(robot, make_scene(robot, 12, np.random.default_rng(0), "overlap"))
    ck = new_checkpoints(state.kernel, 3, 1)
    ck.meta[1] = 3
    ck.ptr[:, 1] = [2, 2, 5]
    ck.grp_f[:, 1, GF_FREE] = [10.0, 10.0, 20.0]
    assert am.index_at(ck, 1, 5.0, 8) == 2
    assert am.index_at(ck, 1, 15.0, 8) == 4  # between distinct snapshot times: interpolated as before
