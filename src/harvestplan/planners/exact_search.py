"""The kernels of the ``exact`` planner: depth-first branch and bound over the simulator's decisions.

A node is a simulator state (kernel layout, :mod:`harvestplan.sim.core`) at a decision:
the group that :func:`harvestplan.sim.core.next_decision` says waits (Algorithm 1) chooses
one of its options, and each option is committed by :func:`harvestplan.sim.core.commit`,
the simulator's own rule. The options of the deciding group ``g`` are

* every (available fruit, arm of ``g`` that reaches it): a pick;
* *finish* (``g`` takes no more fruits), allowed when every remaining fruit is reachable by
  another unfinished group.

A complete path is exactly a plan in kernel form run by
:func:`harvestplan.sim.core.run_plan_kernel` (each group's queue is its picks in path order;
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
from numba import njit

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim import core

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
            hop[g, f] = 0.0 if d == np.inf else axis_time(d, rp[core.RP_VZ], rp[core.RP_AZ])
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
def node_bound(grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, misc: np.ndarray, w: np.ndarray,
               tail: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, hop: np.ndarray) -> float:
    """A lower bound on the makespan of every completion of a state; ``inf`` when none exists.

    ``w [n]`` is each fruit's shortest beam hold (extend + grasp), ``tail [n]`` its retract +
    place, ``hop [G, n]`` the beam hops of :func:`z_hops`. Terms (docs/lower_bound.md,
    "The exact planner's node bound"): the committed
    makespan; per fruit, the earliest free unfinished group that reaches it plus ``w + tail``;
    per group, its free time plus the holds and beam hops of the fruits only it can still
    reach (less the largest hop) plus their shortest tail; over the unfinished groups, the
    mean of free times plus all holds and hops (less the ``|U|`` largest) plus one shortest tail.
    """
    num_groups = grp_f.shape[0]
    num_arms = reach.shape[1]
    lb = misc[core.MI_MAKESPAN]
    load = np.zeros(num_groups)
    hop_max = np.zeros(num_groups)
    tail_g = np.full(num_groups, np.inf)
    t_sum, num_open = 0.0, 0
    for g in range(num_groups):
        if grp_i[g, core.GI_DONE] == 0:
            t_sum += grp_f[g, core.GF_FREE]
            num_open += 1
    total_w, min_tail, left = 0.0, np.inf, 0
    cheapest = np.zeros(fruit_i.shape[0])
    for f in range(fruit_i.shape[0]):
        if core.is_terminal_status(fruit_i[f, core.FI_STATUS], num_arms) or fruit_i[f, core.FI_INFLIGHT] == 1:
            continue
        reachable, owners, owner, first, h_min = False, 0, -1, np.inf, np.inf
        for g in range(num_groups):
            mine = reach[f, grp_off[g]:grp_off[g + 1]].any()
            reachable = reachable or mine
            if mine and grp_i[g, core.GI_DONE] == 0:
                owners += 1
                owner = g
                first = min(first, grp_f[g, core.GF_FREE])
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
        if grp_i[g, core.GI_DONE] == 0 and load[g] > 0:
            lb = max(lb, grp_f[g, core.GF_FREE] + load[g] - hop_max[g] + tail_g[g])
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
    for f in range(n):
        t_ext = axis_time(pos[f, 1], rp[core.RP_VY], rp[core.RP_AY])
        w[f] = t_ext + rp[core.RP_TGRASP]
        tail[f] = t_ext + rp[core.RP_TPLACE]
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


def new_search(arm_f: np.ndarray, grp_f: np.ndarray, grp_i: np.ndarray, fruit_i: np.ndarray, misc: np.ndarray,
               incumbent_s: float) -> SearchArrays:
    """Search arrays with the root state at depth 0 (not yet expanded) and an incumbent makespan."""
    n, num_arms, num_groups = fruit_i.shape[0], arm_f.shape[0], grp_f.shape[0]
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
def _copy_node(d: int, arm_f, grp_f, grp_i, fruit_i, misc) -> None:  # noqa: ANN001
    arm_f[d + 1] = arm_f[d]
    grp_f[d + 1] = grp_f[d]
    grp_i[d + 1] = grp_i[d]
    fruit_i[d + 1] = fruit_i[d]
    misc[d + 1] = misc[d]


@njit(cache=True)
def _apply(d: int, g: int, f: int, a: int, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, out) -> None:  # noqa: ANN001
    """State at depth ``d + 1``: depth ``d``'s with option (f, a) of group ``g`` applied."""
    _copy_node(d, arm_f, grp_f, grp_i, fruit_i, misc)
    if f < 0:
        grp_i[d + 1, g, core.GI_DONE] = 1
    else:
        core.commit(g, f, a, grp_f[d + 1, g, core.GF_FREE], rp, arm_f[d + 1], grp_f[d + 1], grp_i[d + 1],
                    fruit_i[d + 1], pos, grp_off, misc[d + 1], out)


@njit(cache=True)
def _can_finish(g: int, t: float, grp_i, fruit_i, appear, reach, grp_off) -> bool:  # noqa: ANN001
    """Every fruit still to pick is reachable by an unfinished group other than ``g``."""
    num_arms = reach.shape[1]
    for f in range(fruit_i.shape[0]):
        if not core.is_available(f, t, fruit_i, appear, num_arms):
            continue
        ok = False
        for h in range(grp_i.shape[0]):
            if h != g and grp_i[h, core.GI_DONE] == 0:
                for b in range(grp_off[h], grp_off[h + 1]):
                    if reach[f, b]:
                        ok = True
        if not ok and reach[f].any():
            return False
    return True


@njit(cache=True)
def _expand(d: int, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, need, drop, appear, reach, grp_off, w, tail, hop,  # noqa: ANN001
            opt_f, opt_a, opt_lb, opt_n, opt_ptr, out) -> int:
    """Generate and sort the options of the node at depth ``d``; returns the deciding group (-1: a leaf)."""
    g = core.next_decision(grp_f[d], grp_i[d], fruit_i[d], need, drop, appear, reach, grp_off)
    opt_ptr[d] = 0
    if g < 0:
        opt_n[d] = 0
        return -1
    t = grp_f[d, g, core.GF_FREE]
    num_arms = reach.shape[1]
    k = 0
    lbs = np.empty(opt_f.shape[1])
    for f in range(fruit_i.shape[1]):
        if not core.is_available(f, t, fruit_i[d], appear, num_arms):
            continue
        for a in range(grp_off[g], grp_off[g + 1]):
            if reach[f, a]:
                _apply(d, g, f, a, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, out)
                opt_f[d, k], opt_a[d, k] = f, a
                lbs[k] = node_bound(grp_f[d + 1], grp_i[d + 1], fruit_i[d + 1], misc[d + 1], w, tail, reach, grp_off, hop)
                k += 1
    if _can_finish(g, t, grp_i[d], fruit_i[d], appear, reach, grp_off):
        _apply(d, g, -1, g, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, out)
        opt_f[d, k], opt_a[d, k] = -1, g
        lbs[k] = node_bound(grp_f[d + 1], grp_i[d + 1], fruit_i[d + 1], misc[d + 1], w, tail, reach, grp_off, hop)
        k += 1
    order = np.argsort(lbs[:k], kind="mergesort")
    sf, sa = opt_f[d, :k].copy(), opt_a[d, :k].copy()
    for i in range(k):
        opt_f[d, i], opt_a[d, i], opt_lb[d, i] = sf[order[i]], sa[order[i]], lbs[order[i]]
    opt_n[d] = k
    return g


@njit(cache=True)
def search_chunk(max_nodes: int, rp, pos, need, drop, appear, reach, grp_off, w, tail, hop,  # noqa: ANN001
                 arm_f, grp_f, grp_i, fruit_i, misc, opt_f, opt_a, opt_lb, opt_n, opt_ptr, path_f, path_a,
                 best_f, best_a, scalars, best_s) -> None:
    """Run up to ``max_nodes`` node expansions of the depth-first branch and bound (state in the arrays)."""
    out = np.zeros(core.OUT_PUSH0 + core.PUSH_STRIDE * (reach.shape[1] + grp_f.shape[1]))
    depth = scalars[0]
    nodes = 0
    while nodes < max_nodes and scalars[2] == 0:
        d = depth
        if opt_n[d] < 0:  # a new node: expand it
            nodes += 1
            scalars[4] += 1
            g = _expand(d, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, need, drop, appear, reach, grp_off, w, tail,
                        hop, opt_f, opt_a, opt_lb, opt_n, opt_ptr, out)
            scalars[4] += opt_n[d]
            if g < 0:
                core.resolve(np.inf, grp_f[d], grp_i[d], fruit_i[d], need, drop, reach.shape[1])
                ms = misc[d, core.MI_MAKESPAN]
                if ms < best_s[0] - PRUNE_EPS_S:
                    best_s[0] = ms
                    best_f[:d] = path_f[:d]
                    best_a[:d] = path_a[:d]
                    scalars[1] = d
        i = opt_ptr[d]
        if i < opt_n[d] and opt_lb[d, i] < best_s[0] - PRUNE_EPS_S:
            opt_ptr[d] = i + 1
            f, a = opt_f[d, i], opt_a[d, i]
            g = a if f < 0 else 0
            if f >= 0:
                for h in range(grp_off.shape[0] - 1):
                    if grp_off[h] <= a < grp_off[h + 1]:
                        g = h
            _apply(d, g, f, a, rp, arm_f, grp_f, grp_i, fruit_i, misc, pos, grp_off, out)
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


def warm_up_kernels(state) -> None:  # noqa: ANN001 - a PlanningState (imported lazily: no cycle)
    """Compile the search kernels on a small state (see :mod:`harvestplan.planners.warmup`)."""
    s = new_search(state.arm_f, state.grp_f, state.grp_i, state.fruit_i, state.misc, np.inf)
    w, tail = fruit_times(state.pos, state.rp)
    hop = z_hops(state.pos, state.reach, state.grp_off, state.rp)
    search_chunk(10, state.rp, state.pos, state.need, state.drop, state.appear, state.reach, state.grp_off, w, tail,
                 hop, *s.kernel())
    frontier_bound(int(s.scalars[0]), s.opt_lb, s.opt_n, s.opt_ptr, float(s.best_s[0]))
