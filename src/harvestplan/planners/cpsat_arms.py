"""The v2 CP-SAT model of the relaxation: beams, arms and vertical interference (docs/lower_bound.md).

Variables per open fruit ``i`` (integer milliseconds): ``A_i`` the approach start, ``S_i`` the
extension start (approach end); ``D_i`` = extend + grasp, ``E_i`` = extension, ``T_i`` =
retract + place are constants. Per (group, fruit) and (arm, fruit) presence literals, exactly
one arm per fruit.

* beam interval ``[A_i, S_i + D_i)`` per group (optional), no overlap per group;
* arm interval ``[A_i, S_i + D_i + E_i + t_place)`` per arm (optional), no overlap per arm;
* a circuit per beam: ``i -> j`` gives ``S_j >= S_i + D_i + t_z(z_i, z_j)`` and ``A_j >= S_i + D_i``;
* a circuit per arm: ``i -> j`` gives ``S_j >= S_i + D_i + E_i + t_x(x_i, x_j)`` and
  ``A_j >= S_i + D_i + E_i + t_place``;
* the approach ``S_j - A_j`` is at least the travel that pushes cannot shorten (a move
  against the only direction the arm or beam can be pushed in);
* height windows (span < ``d_z``): one no-overlap over the windows' fruits; pairs of fruits
  that would invert neighbouring beams: no overlap when both are assigned that way;
* ``C >= S_i + D_i + T_i``; minimise ``C``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.planners.beam_arcs import pair_gap_s
from harvestplan.planners.cpsat_model import Z_EPS_M, Relaxation, _horizon, floor_ms, height_windows


def _unshortened(pushed_up: bool, pushed_down: bool, delta: float) -> bool:
    """Pushes cannot shorten a move of ``delta`` (target - origin) of an entity pushed only so.

    Pushes move an arm or a beam in one direction each (away from the pusher): an entity
    pushed only towards + is at ``p >= origin`` when its move starts, so ``|target - p| >=
    |delta|`` when ``delta <= 0``; symmetrically for -. An entity never pushed: always.
    """
    if pushed_up and pushed_down:
        return False
    if pushed_up:
        return delta <= 0.0
    if pushed_down:
        return delta >= 0.0
    return True


class ArmsModel:
    """Builds the v2 model; attributes hold the variables for the solution reader.

    Attributes:
        model: The CpModel.
        makespan: Objective variable.
        ext_start: ``S_i`` per fruit index; ``app_start``: ``A_i``.
        arm_present: ``(arm, i) -> literal``.
    """

    def __init__(self, rel: Relaxation, lower_s: float, window_chains: bool = False) -> None:
        from ortools.sat.python import cp_model

        self.rel = rel
        self.model = model = cp_model.CpModel()
        m = len(rel.fruits)
        self.dur = [floor_ms(d) for d in rel.dur_s]
        self.tail = [floor_ms(t) for t in rel.tail_s]
        self.ext = [floor_ms(e) for e in rel.ext_s]
        self.place = floor_ms(rel.t_place_s)
        self.horizon = horizon = _horizon(rel)
        self.makespan = model.new_int_var(min(floor_ms(lower_s), horizon), horizon, "makespan")
        self.ext_start, self.app_start, self.app_dur = [], [], []
        for i in range(m):
            gs = [g for g, idx in enumerate(rel.groups) if i in set(idx.tolist())]
            s_lb = min(floor_ms(rel.release_s[g]) + floor_ms(rel.any_s[g, i]) for g in gs)
            a_lb = min(floor_ms(rel.release_s[g]) for g in gs)
            s = model.new_int_var(s_lb, horizon, f"ext_start_f{i}")
            a = model.new_int_var(a_lb, horizon, f"app_start_f{i}")
            app = model.new_int_var(0, horizon, f"app_dur_f{i}")
            model.add(s == a + app)
            self.app_dur.append(app)
            model.add(self.makespan >= s + self.dur[i] + self.tail[i])
            self.ext_start.append(s)
            self.app_start.append(a)
        self.arm_present: dict[tuple[int, int], Any] = {}
        self.grp_present: dict[tuple[int, int], Any] = {}
        self.beam_iv: dict[tuple[int, int], Any] = {}
        # (group, fruit) -> [(literal, ms)] of the beam's / the arms' arcs into the fruit
        self.beam_in: dict[tuple[int, int], list] = {}
        self.arm_in: dict[tuple[int, int], list] = {}
        # ("beam" | "arm", fruit) -> [(literal, ms)]: arcs whose travel the approach must cover
        self.app_in: dict[tuple[str, int], list] = {}
        # arm -> fruit -> [(literal, ms)]: time from the arm's previous place end to S
        self.arm_gap_in: dict[int, dict[int, list]] = {}
        for i in range(m):
            lits = []
            for arm in np.flatnonzero(rel.reach[i]):
                self.arm_present[int(arm), i] = lit = model.new_bool_var(f"arm{arm}_f{i}")
                lits.append(lit)
            model.add_exactly_one(lits)
        for g, idx in enumerate(rel.groups):
            self._group(g, idx)
        for arm_id in range(rel.reach.shape[1]):
            self._arm(arm_id)
        self._interference()
        if window_chains:
            self._window_chains()
        self._loads()
        model.minimize(self.makespan)

    def _group(self, g: int, idx: np.ndarray) -> None:
        """Presence, beam intervals, no-overlap and the beam circuit of group ``g``."""
        rel, model = self.rel, self.model
        lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
        up, down = g < len(rel.groups) - 1, g > 0  # pushed up by groups below, down by groups above
        rel_g = floor_ms(float(rel.release_s[g]))
        intervals, arcs = [], []
        for i in idx.tolist():
            p = model.new_bool_var(f"group{g}_f{i}")
            model.add(p == sum(self.arm_present[a, i] for a in range(lo, hi) if (a, i) in self.arm_present))
            self.grp_present[g, i] = p
            s, a_, d = self.ext_start[i], self.app_start[i], self.dur[i]
            iv = model.new_optional_interval_var(a_, self.app_dur[i] + d, s + d, p, f"beam_g{g}_f{i}")
            self.beam_iv[g, i] = iv
            intervals.append(iv)
            model.add(s >= rel_g + floor_ms(rel.any_s[g, i])).only_enforce_if(p)
            model.add(a_ >= rel_g).only_enforce_if(p)
            lit0 = model.new_bool_var(f"beam_first_g{g}_f{i}")
            self.beam_in.setdefault((g, i), []).append((lit0, floor_ms(rel.first_s[g, i])))
            if _unshortened(up, down, rel.pos[i, 2] - rel.grp_z0[g]):
                model.add(self.app_dur[i] >= floor_ms(rel.any_s[g, i])).only_enforce_if(lit0)
                self.app_in.setdefault(("beam", i), []).append((lit0, floor_ms(rel.any_s[g, i])))
            arcs += [(0, i + 1, lit0), (i + 1, 0, model.new_bool_var(f"beam_last_g{g}_f{i}")), (i + 1, i + 1, ~p)]
            for j in idx.tolist():
                if j != i:
                    lit = model.new_bool_var(f"beam_arc_g{g}_f{i}_f{j}")
                    arcs.append((i + 1, j + 1, lit))
                    sj, aj = self.ext_start[j], self.app_start[j]
                    tz = floor_ms(rel.setup_s[i, j])
                    gap = floor_ms(rel.beam_gap_s[g, i, j])
                    self.beam_in.setdefault((g, j), []).append((lit, gap))
                    model.add(sj >= s + d + gap).only_enforce_if(lit)
                    model.add(aj >= s + d).only_enforce_if(lit)
                    self._arm_pairs(g, i, j, lit, gap)
                    if tz > 0 and _unshortened(up, down, rel.pos[j, 2] - rel.pos[i, 2]):
                        model.add(self.app_dur[j] >= tz).only_enforce_if(lit)
                        self.app_in.setdefault(("beam", j), []).append((lit, tz))
        arcs.append((0, 0, model.new_bool_var(f"beam_empty_g{g}")))
        model.add_circuit(arcs)
        model.add_no_overlap(intervals)

    def _arm_pairs(self, g: int, i: int, j: int, lit: Any, least_ms: int) -> None:
        """Beam arc ``i -> j`` with given arms: the gap of that arm pair when it exceeds the arc's least."""
        rel, model = self.rel, self.model
        lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
        up, down = g < len(rel.groups) - 1, g > 0
        pi, pj = rel.pos[i], rel.pos[j]
        for a in range(lo, hi):
            for b in range(lo, hi):
                if (a, i) not in self.arm_present or (b, j) not in self.arm_present:
                    continue
                c = floor_ms(pair_gap_s(pi[0], pi[2], pj[0], pj[2], float(rel.ext_s[i]), rel.t_place_s, abs(b - a),
                                        b > a, up, down, rel.d_x_m, *rel.axes))
                if c > least_ms:
                    model.add(self.ext_start[j] >= self.ext_start[i] + self.dur[i] + c).only_enforce_if(
                        [lit, self.arm_present[a, i], self.arm_present[b, j]])

    def _arm(self, a: int) -> None:
        """Arm intervals, no-overlap and the arm circuit of arm ``a``."""
        rel, model = self.rel, self.model
        g = int(np.searchsorted(rel.grp_off, a, side="right") - 1)
        lo, hi = int(rel.grp_off[g]), int(rel.grp_off[g + 1])
        right, left = a > lo, a < hi - 1  # pushed right by siblings on its left, left by those on its right
        mine = [i for i in range(len(rel.fruits)) if (a, i) in self.arm_present]
        rel_a = floor_ms(float(rel.arm_release_s[a]))
        intervals, arcs = [], []
        for i in mine:
            q = self.arm_present[a, i]
            s, a_, d, e = self.ext_start[i], self.app_start[i], self.dur[i], self.ext[i]
            busy_end = s + d + e + self.place
            intervals.append(model.new_optional_interval_var(a_, self.app_dur[i] + d + e + self.place, busy_end, q,
                                                            f"arm{a}_iv_f{i}"))
            model.add(a_ >= rel_a).only_enforce_if(q)
            tx0 = floor_ms(rel.x0time_s[a, i])
            model.add(s >= tx0).only_enforce_if(q)  # x legs from the arm's x at time 0 (initial state)
            lit0 = model.new_bool_var(f"arm_first_a{a}_f{i}")
            if tx0 > 0 and _unshortened(right, left, rel.pos[i, 0] - rel.arm_x0[a]):
                model.add(self.app_dur[i] >= tx0).only_enforce_if(lit0)
                self.arm_in.setdefault((g, i), []).append((lit0, tx0))
                self.app_in.setdefault(("arm", i), []).append((lit0, tx0))
            gaps = self.arm_gap_in.setdefault(a, {})
            gaps.setdefault(i, []).append((lit0, tx0))
            arcs += [(0, i + 1, lit0), (i + 1, 0, model.new_bool_var(f"arm_last_a{a}_f{i}")), (i + 1, i + 1, ~q)]
            for j in mine:
                if j != i:
                    lit = model.new_bool_var(f"arm_arc_a{a}_f{i}_f{j}")
                    arcs.append((i + 1, j + 1, lit))
                    sj, aj = self.ext_start[j], self.app_start[j]
                    tx = floor_ms(rel.xtime_s[i, j])
                    model.add(sj >= s + d + e + tx).only_enforce_if(lit)
                    model.add(aj >= s + d + e + self.place).only_enforce_if(lit)
                    if tx > 0 and _unshortened(right, left, rel.pos[j, 0] - rel.pos[i, 0]):
                        model.add(self.app_dur[j] >= tx).only_enforce_if(lit)
                        self.arm_in.setdefault((g, j), []).append((lit, tx))
                        self.app_in.setdefault(("arm", j), []).append((lit, tx))
                        gaps.setdefault(j, []).append((lit, tx))
                    elif tx > self.place:
                        gaps.setdefault(j, []).append((lit, tx - self.place))
        arcs.append((0, 0, model.new_bool_var(f"arm_empty_a{a}")))
        model.add_circuit(arcs)
        model.add_no_overlap(intervals)

    def _interference(self) -> None:
        """Height windows (one fruit at a time) and inverted pairs of neighbouring groups."""
        rel, model = self.rel, self.model
        num_groups = len(rel.groups)
        if num_groups < 2:
            return
        fruit_iv = []
        for i in range(len(rel.fruits)):
            s, d = self.ext_start[i], self.dur[i]
            if num_groups == 2:  # whole [approach start, grasp end] (commit-order argument)
                a_ = self.app_start[i]
                fruit_iv.append(model.new_interval_var(a_, self.app_dur[i] + d, s + d, f"fruit_iv_f{i}"))
            else:  # only the stationary extend + grasp (safety at every instant)
                fruit_iv.append(model.new_fixed_size_interval_var(s, d, f"fruit_iv_f{i}"))
        for win in height_windows(rel):
            model.add_no_overlap([fruit_iv[i] for i in win.tolist()])
        z = rel.pos[:, 2]
        for g in range(num_groups - 1):
            for f in rel.groups[g].tolist():
                for h in rel.groups[g + 1].tolist():
                    # f on the upper beam at least d_z below h on the lower one (not already in a window)
                    if f != h and z[h] - z[f] >= rel.d_z_m - Z_EPS_M:
                        model.add_no_overlap([self.beam_iv[g, f], self.beam_iv[g + 1, h]])

    def _window_chains(self) -> None:
        """Each height window's picks as a chain with the window gaps (docs/lower_bound.md, item 23).

        A circuit over the window's fruits (extension-start order) whose arc ``i -> j`` means
        ``j`` is the window's next pick after ``i``: then ``S_j >= S_i + D_i + gap``, the least
        gap over the group cases (item 21), and each case's own gap when both picks' group
        literals say that case.
        """
        from harvestplan.planners.window_bound import window_gap_cases

        rel, model = self.rel, self.model
        if len(rel.groups) < 2:
            return
        for k, win in enumerate(height_windows(rel)):
            w = win.tolist()
            if len(w) < 2:
                continue
            same, cross, mem = window_gap_cases(rel, win)
            arcs = []
            for a, i in enumerate(w):
                arcs += [(0, a + 1, model.new_bool_var(f"win{k}_first_{a}")), (a + 1, 0, model.new_bool_var(f"win{k}_last_{a}"))]
                for b, j in enumerate(w):
                    raw = [(same[g, a, b] if g == h else cross[g, h, a, b], g, h) for g in range(len(rel.groups))
                           for h in range(len(rel.groups)) if a != b and mem[g, a] and mem[h, b]]
                    cases = [(floor_ms(v), g, h) for v, g, h in raw if np.isfinite(v)]
                    if not cases:
                        continue
                    lit = model.new_bool_var(f"win{k}_arc_{a}_{b}")
                    arcs.append((a + 1, b + 1, lit))
                    least = min(c[0] for c in cases)
                    gain = self.ext_start[i] + self.dur[i]
                    model.add(self.ext_start[j] >= gain + least).only_enforce_if(lit)
                    for value, g, h in cases:
                        if value > least:
                            model.add(self.ext_start[j] >= gain + value).only_enforce_if(
                                [lit, self.grp_present[g, i], self.grp_present[h, j]])
            model.add_circuit(arcs)

    def _loads(self) -> None:
        """Redundant load cuts: each beam's picks, with the setup before each, end before ``C``.

        ``gap_{g,i}`` (the time from the beam's previous grasp end, or release, to ``S_i``)
        is at least the z travel of the chosen beam arc and the unshortened x travel of the
        chosen arm arc; summing along the beam's sequence, ``C >= release_g + sum (D_i +
        gap_{g,i}) + min tail``. Linear in the arc literals, so the LP relaxation sees it.
        """
        rel, model = self.rel, self.model
        for g, idx in enumerate(rel.groups):
            if len(idx) == 0:
                continue
            terms = []
            for i in idx.tolist():
                gap = model.new_int_var(0, self.horizon, f"gap_g{g}_f{i}")
                model.add(gap >= sum(c * lit for lit, c in self.beam_in.get((g, i), [])))
                if (g, i) in self.arm_in:
                    model.add(gap >= sum(c * lit for lit, c in self.arm_in[g, i]))
                terms.append(self.dur[i] * self.grp_present[g, i] + gap)
            min_tail = min(self.tail[i] for i in idx.tolist())
            model.add(self.makespan >= floor_ms(float(rel.release_s[g])) + sum(terms) + min_tail)
        for a, gaps in self.arm_gap_in.items():  # arm sequence: gap from the previous place end to S
            mine = [i for i in range(len(rel.fruits)) if (a, i) in self.arm_present]
            work = sum((self.dur[i] + self.ext[i] + self.place) * self.arm_present[a, i] for i in mine)
            model.add(self.makespan >= floor_ms(float(rel.arm_release_s[a])) + work
                      + sum(c * lit for i in mine for lit, c in gaps.get(i, [])))
        for (_, i), arcs in self.app_in.items():  # approach >= unshortened travel of its beam (arm) arc
            model.add(self.app_dur[i] >= sum(c * lit for lit, c in arcs))
        if len(rel.groups) == 2:  # a height window's [A, G] intervals are disjoint
            a_lb = floor_ms(float(min(rel.release_s.min(), rel.arm_release_s.min())))
            for win in height_windows(rel):
                w = win.tolist()
                model.add(self.makespan >= a_lb + sum(self.dur[i] + self.app_dur[i] for i in w)
                          + min(self.tail[i] for i in w))
