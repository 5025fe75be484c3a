"""The beams' routing relaxation as a CP-SAT model (``model="routes"``; docs/lower_bound.md item 25).

Each group's picks form one route from the group's start: the first pick costs its first-pick
setup (items 5-6), every later one the beam gap from its predecessor (item 19, the least over
the arm pairs), each its extend + grasp, and the route ends with its last pick's retract +
place. The makespan is at least every group's release plus its route. The model: per group a
circuit (``add_circuit``) over a depot and the fruits it reaches (a self-loop: the fruit is
not on this route), each fruit on exactly one route, ``C >= release_g + cost of route g``,
minimise ``C``. Item 20(b)'s assignment is the same routes without the circuit (subtours
allowed) and averaged over the groups; here each route is charged on its own (the most loaded
group counts) and the routes are paths. Small: one literal per arc, no intervals, so on 25-50
fruit scenes CP-SAT often proves its optimum in seconds (docs/benchmarks.md, session 8).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.planners.cpsat_model import Relaxation, floor_ms


class RoutesModel:
    """The routing model of a relaxation (module docstring).

    Args:
        rel: The relaxation's data.
        lower_s: A proven bound (the analytic one) used as the makespan variable's floor.

    Attributes:
        model: The ``CpModel``; ``makespan`` its objective variable (milliseconds).
        arcs: Per group, ``{(i, j): literal}`` over fruit indices, ``-1`` the depot.
    """

    def __init__(self, rel: Relaxation, lower_s: float) -> None:
        from ortools.sat.python import cp_model

        self.rel = rel
        self.model = cp_model.CpModel()
        horizon = self._horizon()
        self.makespan = self.model.new_int_var(min(floor_ms(lower_s), horizon), horizon, "makespan")
        self.arcs: list[dict[tuple[int, int], Any]] = []
        on_route: list[list[Any]] = [[] for _ in rel.fruits]
        for g in range(len(rel.groups)):
            self._route(g, on_route)
        for lits in on_route:
            self.model.add_exactly_one(lits)
        self.model.minimize(self.makespan)

    def _horizon(self) -> int:
        """A makespan no route can exceed: every fruit with its largest costs, one route."""
        rel = self.rel
        gaps = np.where(np.isfinite(rel.beam_gap_s), rel.beam_gap_s, 0.0).max(initial=0.0)
        per = float(rel.dur_s.sum() + len(rel.fruits) * max(gaps, float(rel.first_s.max(initial=0.0))))
        return floor_ms(float(rel.release_s.max(initial=0.0)) + per + float(rel.tail_s.max(initial=0.0))) + 2

    def _route(self, g: int, on_route: list[list[Any]]) -> None:
        """Group ``g``'s circuit and its load constraint."""
        rel, md = self.rel, self.model
        idx = [int(i) for i in rel.groups[g]]
        depot = len(rel.fruits)
        used = md.new_bool_var(f"used_{g}")
        circuit: list[tuple[int, int, Any]] = [(depot, depot, ~used)]
        arcs: dict[tuple[int, int], Any] = {}
        terms = []
        for j in idx:
            here = md.new_bool_var(f"on_{g}_{j}")
            on_route[j].append(here)
            md.add_implication(here, used)  # a route with picks passes the depot: one path from the start
            circuit.append((j, j, ~here))
            for key, cost in (((-1, j), rel.first_s[g, j] + rel.dur_s[j]), ((j, -1), rel.tail_s[j])):
                arcs[key] = md.new_bool_var(f"arc_{g}_{key[0]}_{key[1]}")
                terms.append(floor_ms(float(cost)) * arcs[key])
            for i in idx:
                if i != j and np.isfinite(rel.beam_gap_s[g, i, j]):
                    arcs[i, j] = md.new_bool_var(f"arc_{g}_{i}_{j}")
                    terms.append(floor_ms(float(rel.beam_gap_s[g, i, j] + rel.dur_s[j])) * arcs[i, j])
        circuit += [(depot if i < 0 else i, depot if j < 0 else j, lit) for (i, j), lit in arcs.items()]
        md.add_circuit(circuit)
        md.add(self.makespan >= floor_ms(float(rel.release_s[g])) + sum(terms))
        self.arcs.append(arcs)

    def read_group(self, solver: Any, g: int) -> tuple[list[int], tuple[int, ...]]:
        """Group ``g``'s fruit indices in route order, and ``-1`` arms (the decoder chooses)."""
        nxt = {i: j for (i, j), lit in self.arcs[g].items() if solver.boolean_value(lit)}
        order: list[int] = []
        at = nxt.get(-1, -1)
        while at >= 0 and len(order) <= len(self.rel.fruits):
            order.append(at)
            at = nxt.get(at, -1)
        return order, tuple(-1 for _ in order)
