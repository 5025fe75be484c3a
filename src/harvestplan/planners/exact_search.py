"""The kernels of the ``exact`` planner: depth-first branch and bound over the simulator's decisions.

A node is a simulator state (kernel layout, :mod:`harvestplan.sim.core`) at a decision:
the group that :func:`harvestplan.sim.core.next_decision` says waits (Algorithm 1) chooses
one of its options, and each option is committed by :func:`harvestplan.sim.core.commit`,
the simulator's own rule. The options of the deciding group ``g`` are

* every (available fruit, arm of ``g`` that reaches it): a pick;
* *finish* (``g`` takes no more fruits), allowed when every remaining fruit is reachable by
  another unfinished group.

A complete path is exactly a plan in kernel form run by
:func:`harvestplan.sim.plan_run.run_plan_kernel` (each group's queue is its picks in path order;
a queue that runs out is a finished group) and every such plan is one path, so the tree
holds every plan the simulator can execute: the smallest makespan at its leaves is the
optimum of the simulator itself, not of a relaxation.

Pruning uses :func:`node_bound`, a lower bound on the makespan of every completion of a
node (docs/lower_bound.md, "The exact planner's node bound"); children are searched in
increasing bound. The search runs in chunks of nodes so that a stopping rule can be checked
between chunks; all of its state lives in :class:`SearchArrays` (kept between chunks).
When it stops early the proven bound is the smallest bound of an unexplored child on the
stack (or the incumbent, if smaller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core
from harvestplan.sim import state as ks
from harvestplan.sim.state import KernelState
from harvestplan.util.jit import njit

PRUNE_EPS_S = 1e-9


@njit(cache=True)
def z_hops(pos: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, rp: np.ndarray) -> np.ndarray:
    """``hop [G, n]``: beam time to each fruit from the nearest (in z) other fruit group ``g`` reaches.

    Any pick of ``g`` entered from another pick of ``g`` costs at least this beam travel; the
    nearest fruit is taken over the whole scene (a superset of what is left), so the value
    stays a lower bound at every node. ``inf`` where ``g`` does not reach the fruit.
    """
    num_groups, n = grp_off.shape[0] - 1, pos.shape[0]
    hop = np.full((num_groups, n), np.inf)
    for g in range(num_groups):
        for f in range(n):
            if not reach[f, grp_off[g]:grp_off[g + 1]].any():
                continue
            d = np.inf
            for h in range(n):
                if h != f and reach[h, grp_off[g]:grp_off[g + 1]].any():
                    d = min(d, abs(pos[h, 2] - pos[f, 2]))
            hop[g, f] = 0.0 if d == np.inf else axis_time(d, ks.speeds_mps(rp)[2], ks.accels_mps2(rp)[2])
    return hop


@njit(cache=True)
def _sum_largest(values: np.ndarray, k: int) -> float:
    """Sum of the ``k`` largest entries (``values`` is overwritten; ``k`` is small: the number of groups)."""
    total = 0.0
    for _ in range(min(k, values.shape[0])):
        i = np.argmax(values)
        total += values[i]
        values[i] = -np.inf
    return total


@njit(cache=True)
def node_bound(s: KernelState, w: np.ndarray, tail: np.ndarray, hop: np.ndarray) -> float:
    """A lower bound on the makespan of every completion of state ``s``; ``inf`` when none exists.

    ``w [n]`` is each fruit's shortest beam hold (extend + grasp), ``tail [n]`` its retract +
    place, ``hop [G, n]`` the beam hops of :func:`z_hops`. Terms (docs/lower_bound.md,
    "The exact planner's node bound"): the committed makespan; per fruit, the earliest free
    unfinished group that reaches it plus ``w + tail``; per group, its free time plus the holds
    and beam hops of the fruits only it can still reach (less the largest hop) plus their
    shortest tail; over the unfinished groups, the mean of free times plus all holds and hops
    (less the ``|U|`` largest) plus one shortest tail.
    """
    reach, grp_off = s.reach, s.grp_off
    num_groups = grp_off.shape[0] - 1
    num_arms = reach.shape[1]
    lb = ks.makespan_s(s)
    load = np.zeros(num_groups)
    hop_max = np.zeros(num_groups)
    tail_g = np.full(num_groups, np.inf)
    t_sum, num_open = 0.0, 0
    for g in range(num_groups):
        if not ks.group_finished(s, g):
            t_sum += ks.group_free_s(s, g)
            num_open += 1
    total_w, min_tail, left = 0.0, np.inf, 0
    cheapest = np.zeros(reach.shape[0])
    for f in range(reach.shape[0]):
        if ks.is_finished(ks.fruit_status(s, f), num_arms) or ks.fruit_in_flight(s, f):
            continue
        reachable, owners, owner, first, h_min = False, 0, -1, np.inf, np.inf
        for g in range(num_groups):
            mine = bool(reach[f, grp_off[g]:grp_off[g + 1]].any())
            reachable = reachable or mine
            if mine and not ks.group_finished(s, g):
                owners += 1
                owner = g
                first = min(first, ks.group_free_s(s, g))
                h_min = min(h_min, hop[g, f])
        if not reachable:
            continue  # an invalid target: no plan picks it
        if owners == 0:
            return np.inf
        cheapest[left] = h_min
        left += 1
        lb = max(lb, first + w[f] + tail[f])
        total_w += w[f] + h_min
        min_tail = min(min_tail, tail[f])
        if owners == 1:
            load[owner] += w[f] + hop[owner, f]
            hop_max[owner] = max(hop_max[owner], hop[owner, f])
            tail_g[owner] = min(tail_g[owner], tail[f])
    for g in range(num_groups):
        if not ks.group_finished(s, g) and load[g] > 0:
            lb = max(lb, ks.group_free_s(s, g) + load[g] - hop_max[g] + tail_g[g])
    if left > 0 and num_open > 0:
        largest = _sum_largest(cheapest[:left], num_open)  # the hops from each group's start
        lb = max(lb, (t_sum + total_w - largest + min_tail) / num_open)
    return lb


@njit(cache=True)
def fruit_times(pos: np.ndarray, rp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(w [n], tail [n])``: shortest beam hold (extend + grasp) and retract + place of each fruit."""
    n = pos.shape[0]
    w = np.empty(n)
    tail = np.empty(n)
    t_grasp, t_place = ks.grasp_place_s(rp)
    vy, ay = ks.speeds_mps(rp)[1], ks.accels_mps2(rp)[1]
    for f in range(n):
        t_ext = axis_time(pos[f, 1], vy, ay)
        w[f] = t_ext + t_grasp
        tail[f] = t_ext + t_place
    return w, tail


@dataclass
class SearchArrays:
    """Everything the search keeps between chunks (``D`` depths, ``K`` options per node).

    Attributes:
        arm_f, grp_f, grp_i, fruit_i, misc: Node states per depth ``[D, ...]``.
        opt_f, opt_a, opt_lb: Options per depth ``[D, K]`` (fruit, arm; fruit -1 = finish the
            group in ``opt_a``) sorted by bound; ``opt_n [D]`` their number, ``opt_ptr [D]`` the next.
        path_f, path_a: The decisions on the path ``[D]``; ``best_f, best_a`` the incumbent's.
        scalars: ``[depth, best_len, done, nodes, evaluations]``; ``best_s [1]`` the incumbent.
    """

    arm_f: np.ndarray
    grp_f: np.ndarray
    grp_i: np.ndarray
    fruit_i: np.ndarray
    misc: np.ndarray
    opt_f: np.ndarray
    opt_a: np.ndarray
    opt_lb: np.ndarray
    opt_n: np.ndarray
    opt_ptr: np.ndarray
    path_f: np.ndarray
    path_a: np.ndarray
    best_f: np.ndarray
    best_a: np.ndarray
    scalars: np.ndarray
    best_s: np.ndarray

    def kernel(self) -> tuple[np.ndarray, ...]:
        """The arrays in the order :func:`search_chunk` takes them."""
        return (self.arm_f, self.grp_f, self.grp_i, self.fruit_i, self.misc, self.opt_f, self.opt_a, self.opt_lb,
                self.opt_n, self.opt_ptr, self.path_f, self.path_a, self.best_f, self.best_a, self.scalars,
                self.best_s)


def new_search(root: KernelState, incumbent_s: float) -> SearchArrays:
    """Search arrays with the root state at depth 0 (not yet expanded) and an incumbent makespan."""
    arm_f, grp_f, grp_i, fruit_i, misc = ks.dynamic_arrays(root)
    n, num_arms, num_groups = ks.num_fruits(root), ks.num_arms(root), ks.num_groups(root)
    depth, k = n + num_groups + 2, n * num_arms + 1

    def stack(a: np.ndarray) -> np.ndarray:
        s = np.zeros((depth, *a.shape), dtype=a.dtype)
        s[0] = a
        return s

    return SearchArrays(stack(arm_f), stack(grp_f), stack(grp_i), stack(fruit_i), stack(misc),
                        np.zeros((depth, k), np.int64), np.zeros((depth, k), np.int64), np.zeros((depth, k)),
                        np.full(depth, -1, np.int64), np.zeros(depth, np.int64), np.zeros(depth, np.int64),
                        np.zeros(depth, np.int64), np.zeros(depth, np.int64), np.zeros(depth, np.int64),
                        np.zeros(5, np.int64), np.array([float(incumbent_s)]))


@njit(cache=True)
def _node(st: KernelState, d: int, arm_f, grp_f, grp_i, fruit_i, misc) -> KernelState:  # noqa: ANN001
    """The state at depth ``d``: the static fields of ``st`` with that depth's dynamic arrays (views)."""
    return KernelState(st.rp, st.pos, st.need, st.drop, st.appear, st.reach, st.grp_off, st.arm_group, arm_f[d],
                       grp_f[d], grp_i[d], fruit_i[d], misc[d])


@njit(cache=True)
def _apply(st: KernelState, d: int, g: int, f: int, a: int, arm_f, grp_f, grp_i, fruit_i, misc, out) -> KernelState:  # noqa: ANN001
    """State at depth ``d + 1``: depth ``d``'s with option (f, a) of group ``g`` applied (f < 0: finish ``g``)."""
    arm_f[d + 1] = arm_f[d]
    grp_f[d + 1] = grp_f[d]
    grp_i[d + 1] = grp_i[d]
    fruit_i[d + 1] = fruit_i[d]
    misc[d + 1] = misc[d]
    child = _node(st, d + 1, arm_f, grp_f, grp_i, fruit_i, misc)
    if f < 0:
        ks.finish_group(child, g)
    else:
        core.commit(child, g, f, a, ks.group_free_s(child, g), out)
    return child


@njit(cache=True)
def _can_finish(s: KernelState, g: int, t: float) -> bool:
    """Every fruit still to pick is reachable by an unfinished group other than ``g``."""
    reach, grp_off = s.reach, s.grp_off
    for f in range(reach.shape[0]):
        if not ks.is_available(s, f, t) or not reach[f].any():
            continue
        ok = False
        for h in range(grp_off.shape[0] - 1):
            if h != g and not ks.group_finished(s, h) and reach[f, grp_off[h]:grp_off[h + 1]].any():
                ok = True
        if not ok:
            return False
    return True


@njit(cache=True)
def _expand(st: KernelState, d: int, arm_f, grp_f, grp_i, fruit_i, misc, w, tail, hop,  # noqa: ANN001
            opt_f, opt_a, opt_lb, opt_n, opt_ptr, out) -> int:
    """Generate and sort the options of the node at depth ``d``; returns the deciding group (-1: a leaf)."""
    node = _node(st, d, arm_f, grp_f, grp_i, fruit_i, misc)
    g = core.next_decision(node)
    opt_ptr[d] = 0
    if g < 0:
        opt_n[d] = 0
        return -1
    t = ks.group_free_s(node, g)
    reach, grp_off = st.reach, st.grp_off
    k = 0
    lbs = np.empty(opt_f.shape[1])
    for f in range(reach.shape[0]):
        if not ks.is_available(node, f, t):
            continue
        for a in range(grp_off[g], grp_off[g + 1]):
            if reach[f, a]:
                child = _apply(st, d, g, f, a, arm_f, grp_f, grp_i, fruit_i, misc, out)
                opt_f[d, k], opt_a[d, k] = f, a
                lbs[k] = node_bound(child, w, tail, hop)
                k += 1
    if _can_finish(node, g, t):
        child = _apply(st, d, g, -1, g, arm_f, grp_f, grp_i, fruit_i, misc, out)
        opt_f[d, k], opt_a[d, k] = -1, g
        lbs[k] = node_bound(child, w, tail, hop)
        k += 1
    order = np.argsort(lbs[:k], kind="mergesort")
    sf, sa = opt_f[d, :k].copy(), opt_a[d, :k].copy()
    for i in range(k):
        opt_f[d, i], opt_a[d, i], opt_lb[d, i] = sf[order[i]], sa[order[i]], lbs[order[i]]
    opt_n[d] = k
    return g


@njit(cache=True)
def search_chunk(max_nodes: int, max_evals: int, st: KernelState, w, tail, hop,  # noqa: ANN001
                 arm_f, grp_f, grp_i, fruit_i, misc, opt_f, opt_a, opt_lb, opt_n, opt_ptr, path_f, path_a,
                 best_f, best_a, scalars, best_s) -> None:
    """Run up to ``max_nodes`` node expansions of the depth-first branch and bound (state in the arrays).

    The chunk also ends once it has made ``max_evals`` evaluations (checked before each step),
    so an evaluation stop overshoots by at most one node's children.
    """
    out = np.zeros(core.out_size(st.reach.shape[1], st.grp_off.shape[0] - 1))
    depth = scalars[0]
    nodes = 0
    evals0 = scalars[4]
    while nodes < max_nodes and scalars[2] == 0 and scalars[4] - evals0 < max_evals:
        d = depth
        if opt_n[d] < 0:  # a new node: expand it
            nodes += 1
            scalars[4] += 1
            g = _expand(st, d, arm_f, grp_f, grp_i, fruit_i, misc, w, tail, hop, opt_f, opt_a, opt_lb, opt_n,
                        opt_ptr, out)
            scalars[4] += opt_n[d]
            if g < 0:
                leaf = _node(st, d, arm_f, grp_f, grp_i, fruit_i, misc)
                core.resolve(leaf, np.inf)
                ms = ks.makespan_s(leaf)
                if ms < best_s[0] - PRUNE_EPS_S:
                    best_s[0] = ms
                    best_f[:d] = path_f[:d]
                    best_a[:d] = path_a[:d]
                    scalars[1] = d
        i = opt_ptr[d]
        if i < opt_n[d] and opt_lb[d, i] < best_s[0] - PRUNE_EPS_S:
            opt_ptr[d] = i + 1
            f, a = opt_f[d, i], opt_a[d, i]
            g = a if f < 0 else st.arm_group[a]
            _apply(st, d, g, f, a, arm_f, grp_f, grp_i, fruit_i, misc, out)
            path_f[d], path_a[d] = f, a
            depth = d + 1
            opt_n[depth] = -1
        else:
            opt_ptr[d] = opt_n[d]  # pruned: every later option has a bound at least as large
            if d == 0:
                scalars[2] = 1
            else:
                depth = d - 1
    scalars[0] = depth
    scalars[3] += nodes


@njit(cache=True)
def frontier_bound(depth: int, opt_lb: np.ndarray, opt_n: np.ndarray, opt_ptr: np.ndarray, best: float) -> float:
    """The proven bound of an unfinished search: the smallest bound of an unexplored option, or the incumbent."""
    lb = best
    for d in range(depth + 1):
        for i in range(opt_ptr[d], max(opt_n[d], 0)):
            lb = min(lb, opt_lb[d, i])
    if depth > 0 and opt_n[depth] < 0:  # the node just entered is not expanded: its whole subtree is open
        lb = min(lb, opt_lb[depth - 1, opt_ptr[depth - 1] - 1])
    return lb


def warm_up_kernels(state) -> None:  # noqa: ANN001 - a PlanningState (planners.state is not imported here)
    """Compile the search kernels on a small state (``planners/exact.py`` registers it, :mod:`harvestplan.planners.warmup`)."""
    root = state.kernel
    s = new_search(root, np.inf)
    w, tail = fruit_times(root.pos, root.rp)
    hop = z_hops(root.pos, root.reach, root.grp_off, root.rp)
    search_chunk(10, 1 << 62, root, w, tail, hop, *s.kernel())
    frontier_bound(int(s.scalars[0]), s.opt_lb, s.opt_n, s.opt_ptr, float(s.best_s[0]))
