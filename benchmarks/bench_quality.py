"""Plan quality on scene families the policy never saw in training (issue 11).

    python benchmarks/bench_quality.py --quick                  # a few minutes
    python benchmarks/bench_quality.py --cache runs/q.json --write-docs    # the recorded run (resumable)

Every number comes from scenes of **held-out families**: the families the policy file was
trained on (read from its JSON: the curriculum's ``scene_kind`` and ``families``) are refused
as test families. Rows: 25, 50, 100, 200 fruits, static and dynamic (the paper's retries,
``with_retries`` p = 0.2 on the same layouts). Each row is the **mixed** row over all held-out
families (``--scenes`` scenes of each, seeds 3,000,000 + i), followed by a per-family table of
the ratios. Columns: ``ppo`` (one greedy rollout), ``ppo-search`` (1 s), ``greedy``, ``best``
(its default 4 s), a long-budget best-known reference (``best`` with ``--long-s``, at least the
best plan seen in the row's scene), and CP-SAT's proven lower bound (``--lb-s``). Dynamic
rows run the replanning versions (``ppo-search-replan``, ``best-replan``); their long-budget
and bound columns are left empty (no static plan or bound applies to hidden retries).

Also: ``ppo`` planning time (wall, one thread, mean per scene; and the CPU time of the whole
run, simulator included, which does not count waiting for a shared core) at every size; and ``ppo``
against ``greedy`` on ``apple12`` (50, 100 fruits) and on random robots of 2-6 beams with
1-2 arms (``harvestplan.robot.generators.random_robot``), on the same held-out families.

Budgets are work, not wall time (``--wall-clock`` for the old seconds): ``best`` stops after the
iterations one core does in 4 s (``long``: 30 s) and ``ppo-search`` after the evaluations of 1 s,
from the per-size rates measured on the project's machine (``BEST_ITERS_PER_CPU_S``,
``PPO_SEARCH_WORK_1S``: ppo-search's options at 1 CPU-s, docs/benchmarks.md), so the table is the same on any
machine and under any load; the CPU each plan took is printed beside it. The dynamic rows'
replanning planners stop on iterations too: the first plan on the work of their registry's
budget (``best`` 4 s, ``ppo-search`` 1 s), each replan on that of its replan budget (0.5 s, 0.3 s),
at the row's size (``REPLAN_S``, ``PPO_SEARCH_ITERS_PER_CPU_S``). The bound is CP-SAT on one worker
for ``--lb-dtime`` of its deterministic time.

Results are cached per (row, family, scene, planner) in ``--cache`` (JSON), so an
interrupted run resumes (``--settings`` and ``--sizes`` split a run into parts that can run at once, each with
its own cache; the caches merged, one run over them writes the table); ``--write-docs`` replaces the ``## Plan quality on held-out
families`` section of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from benchlib import measured_header, policy_meta, write_section  # noqa: E402

from harvestplan import seeds  # noqa: E402
from harvestplan.planners.cpsat import solve_relaxation  # noqa: E402
from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.planners.replan import ReplanPlanner  # noqa: E402
from harvestplan.planners.state import PlanningState, StatePlanner  # noqa: E402
from harvestplan.planners.stop import MaxIterations, StoppingCriterion  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.generators import random_robot  # noqa: E402
from harvestplan.robot.io import (
    load_robot,  # noqa: E402
    paper_robot,  # noqa: E402
)
from harvestplan.scene.families import FAMILY_NAMES  # noqa: E402
from harvestplan.scene.generators import make_scene, with_retries  # noqa: E402
from harvestplan.scene.scene import Scene  # noqa: E402

SECTION = "## Plan quality on held-out families"
FIRST_SEED = 3_000_000
HELD_OUT = ("overlap", "one-side", "bottom-heavy", "dense")
STATIC = ("ppo", "ppo-search", "greedy", "best", "long", "lb")
DYNAMIC = {"ppo": "ppo", "ppo-search": "ppo-search-replan", "greedy": "greedy", "best": "best-replan"}
# Work per CPU second on the project's 2-core VM (one core), re-measured in session 10 round 2 on main
# 9d50053 (the LNS 1.2-1.4x faster per iteration than session 9's; 18:50-19:10 UTC, load average 4-6,
# docs/benchmarks.md, "Session 10 (issue 11, learn)", round 2) with benchmarks/bench_search_work.py on the
# benchmark's held-out scenes (1 per family), as in sessions 6 and 9: the CPU per plan at the least work
# (best: 1 iteration, its starts alone) and at the previous full budget, the cost per unit of work the
# slope between them (a third, half level checks it). best (fixed CPU-s, ms per LNS iteration), its
# iterations for 4 CPU-s the whole call: 3,779 / 2,256 / 1,363 / 586 at 25 / 50 / 100 / 200 fruits
# (session 9: 4,240 / 2,280 / 1,660 / 900). Between and beyond the sizes: log-log interpolation.
BEST_COST = {25: (0.07, 1.040), 50: (0.12, 1.720), 100: (0.09, 2.869), 200: (0.33, 6.263)}
BEST_ITERS_PER_CPU_S = {n: (4.0 - fixed) / (4e-3 * ms) for n, (fixed, ms) in BEST_COST.items()}
# ppo-search's work of 1 CPU-s per size, the policy rollouts included: sampled batches (2 at 25 fruits,
# 1 at 50 and 100, none at 200), a race of the best distinct rollouts (race_share), local-search
# evaluations, and at 50 fruits kicks (the policy resamples the best plan's tail; session 9, chosen on
# the training families' validation scenes; at 100 fruits a race of 8 on 60 %, session 9 round 2).
# Session 10 round 2: session 9's options cost 1.04 / 0.89 / 1.14 / 1.24 CPU-s at 25 / 50 / 100 / 200
# fruits, their rollouts alone (max_evaluations 0) 0.07 / 0.15 / 0.44 / 0.24; their work (evaluations,
# and kicks at 50) is scaled by (1 - rollouts) / (cost - rollouts): 0.96 / 1.15 / 0.80 / 0.76.
PPO_SEARCH_WORK_1S = {
    25: {"max_evaluations": 99700, "sample_batches": 2, "starts": 4, "race_share": 0.4},
    50: {"max_evaluations": 16000, "sample_batches": 1, "starts": 8, "race_share": 0.6, "kicks": 9, "kick_moves": 2000},
    100: {"max_evaluations": 25400, "sample_batches": 1, "starts": 8, "race_share": 0.6},
    200: {"max_evaluations": 16700, "sample_batches": 0, "starts": 2, "race_share": 0.4},
}
# The replanning planners (dynamic rows): CPU-s of the first plan and of each replan, the registry's
# wall-clock budgets (best-replan 4 s / 0.5 s, ppo-search-replan 1 s / 0.3 s), turned into LNS iterations
# at the row's size (also when fewer fruits are left) by the costs (fixed CPU-s, ms per iteration) above
# for best-replan and below for ppo-search-replan: ppo-search with PPO_SEARCH_WORK_1S's sampled batches
# under an iteration stop (the rollouts, then one local search from the best; session 10 round 2, the
# same scenes): the line through the CPU at 200 and 800 iterations (0.23 / 0.76, 0.73 / 1.96, 1.08 / 2.76,
# 1.14 / 4.86 CPU-s at 25 / 50 / 100 / 200 fruits; at 200 its intercept is negative, -0.10, so the fixed
# cost there is the rollouts' alone, measured with max_evaluations 0). At 50-200 fruits the rollouts cost
# more than a 0.3 s replan: its search is then one iteration (50, 100) or 10 (200).
REPLAN_S = {"best-replan": (4.0, 0.5), "ppo-search-replan": (1.0, 0.3)}
PPO_SEARCH_COST = {25: (0.053, 0.883), 50: (0.32, 2.05), 100: (0.52, 2.80), 200: (0.24, 6.20)}


def per_cpu_s(table: dict[int, float], n: int) -> float:
    """The table's rate at ``n`` fruits (log-log interpolation; the end slopes beyond it)."""
    xs = sorted(table)
    i = min(max(int(np.searchsorted(xs, n)), 1), len(xs) - 1)
    x0, x1 = xs[i - 1], xs[i]
    slope = np.log(table[x1] / table[x0]) / np.log(x1 / x0)
    return float(table[x0] * (n / x0) ** slope)


def iterations_for(cost: dict[int, tuple[float, float]], n: int, cpu_s: float) -> int:
    """LNS iterations whose call costs ``cpu_s`` at ``n`` fruits (fixed cost + ms per iteration, interpolated)."""
    fixed = per_cpu_s({m: f for m, (f, _) in cost.items()}, n)
    per_iter = per_cpu_s({m: c for m, (_, c) in cost.items()}, n)
    return max(1, round(1e3 * (cpu_s - fixed) / per_iter))


def replan_budget(planner: str, n: int) -> dict:
    """The replanning planner's stops at ``n`` fruits: iterations of its first plan and of each replan."""
    first_s, replan_s = REPLAN_S[planner]
    cost = BEST_COST if planner == "best-replan" else PPO_SEARCH_COST
    out = {"first_iterations": iterations_for(cost, n, first_s), "replan_iterations": iterations_for(cost, n, replan_s)}
    return out if planner == "best-replan" else {**out, "sample_batches": nearest_work(n)["sample_batches"]}


class FirstPlanReplan(ReplanPlanner):
    """A :class:`ReplanPlanner` whose first plan and replans have their own stops (both work stops here).

    Args:
        base: The planner that makes and remakes the plan.
        first_stop: Stop of the first plan (on the public scene).
        replan_stop: Stop of each replan (a copy per call).
        name: The column's planner name.
    """

    def __init__(self, base: StatePlanner, first_stop: StoppingCriterion, replan_stop: StoppingCriterion,
                 name: str) -> None:
        super().__init__(base, replan_stop=replan_stop, name=name)
        self.first_stop = first_stop

    def begin(self, robot: Robot, public_scene: Scene, rng: np.random.Generator,
              stop: StoppingCriterion | None = None) -> dict:
        """Plan once within ``first_stop`` (or ``stop``); every replan then gets a copy of ``replan_stop``."""
        info = super().begin(robot, public_scene, rng, self.first_stop if stop is None else stop)
        self._template = self.replan_stop
        return info


def replanner(planner: str, opts: dict, pol: dict) -> FirstPlanReplan:
    """``best-replan`` or ``ppo-search-replan`` (``sample_batches`` of ``opts``) at the work stops of ``opts``."""
    if planner == "best-replan":
        base = get_planner("best")
    else:
        base = get_planner("ppo-search", **pol, sample_batches=opts["sample_batches"])
    assert isinstance(base, StatePlanner)
    return FirstPlanReplan(base, MaxIterations(opts["first_iterations"]), MaxIterations(opts["replan_iterations"]),
                           planner)


def nearest_work(n: int) -> dict:
    """ppo-search's 1 CPU-s options of the calibrated size nearest to ``n`` (log scale)."""
    return PPO_SEARCH_WORK_1S[min(PPO_SEARCH_WORK_1S, key=lambda m: abs(np.log(m / n)))]


def work_budget(col: str, n: int, args: argparse.Namespace) -> tuple[dict, int | None]:
    """Planner options and stop iterations of a static column at ``n`` fruits (work stops)."""
    if col == "best":
        return {}, max(1, round(args.best_s * per_cpu_s(BEST_ITERS_PER_CPU_S, n)))
    if col == "long":
        return {}, max(1, round(args.long_s * per_cpu_s(BEST_ITERS_PER_CPU_S, n)))
    if col == "ppo-search":
        work = nearest_work(n)
        scaled = {k: max(1, round(args.search_s * work[k])) for k in ("max_evaluations", "kicks") if k in work}
        return {**work, **scaled}, None
    return {}, None


def trained_families(meta: dict) -> set[str]:
    """Scene families a policy file's training drew from (its curriculum stages and demonstrations)."""
    fams: set[str] = set()
    for st in meta.get("config", {}).get("stages", []):
        kind = st.get("scene_kind", "uniform")
        fams |= {"uniform", "clustered"} if kind == "mixed" else {kind}
        fams |= set(st.get("families", []) or [])
    return fams


def scenes_for(robot: Robot, family: str, n: int, count: int, dynamic: bool) -> list:
    """``count`` seeded scenes of a family (dynamic ones share the static layouts)."""
    out = []
    for i in range(count):
        sc = make_scene(robot, n, seeds.job_layout_rng(FIRST_SEED + i, n), family)
        if dynamic:
            sc = with_retries(sc, seeds.job_retries_rng(FIRST_SEED + i, n))
        out.append(sc)
    return out


def lower_bound_s(robot: Robot, scene: Scene, opts: dict) -> float:
    """CP-SAT's proven bound: ``lb_dtime`` deterministic units on one worker, or ``lb_s`` wall-clock seconds."""
    state = PlanningState.from_scene(robot, scene)
    if opts.get("lb_dtime") is not None:
        return float(solve_relaxation(state, None, 1, 0, deterministic_time=opts["lb_dtime"]).lower_bound_s)
    return float(solve_relaxation(state, opts["lb_s"], 1, 0).lower_bound_s)


class Runner:
    """Runs planners on scenes, caching each result in a JSON file (resumable)."""

    def __init__(self, cache: Path | None, policy: str | None) -> None:
        self.path = cache
        self.data = json.loads(cache.read_text()) if cache and cache.exists() else {}
        self.pol = {"policy": policy} if policy else {}
        self.warmed: set[str] = set()

    def run(self, key: str, robot: Robot, scene, planner: str, opts: dict | None = None,  # noqa: ANN001
            iterations: int | None = None) -> dict:
        unrecorded = None if planner == "lb" else (opts or {})  # bounds cached before their options were recorded
        cached = self.data.get(key)
        if cached and cached.get("options", unrecorded) == (opts or {}) and cached.get("iterations") == iterations:
            return cached  # a cached result of other work (an older PPO_SEARCH_WORK_1S, BEST_ITERS_PER_CPU_S) is run again
        learned = planner.startswith("ppo")
        if planner == "lb":
            out = {"makespan_s": lower_bound_s(robot, scene.public(), opts or {}), "options": opts or {}}
        else:
            if planner in REPLAN_S and opts:
                p = replanner(planner, opts, self.pol)
            else:
                p = get_planner(planner, **({**self.pol, **(opts or {})} if learned else (opts or {})))
            if planner not in self.warmed:  # the first run of a planner loads and compiles (not planning time)
                p.solve(robot, make_scene(robot, 10, np.random.default_rng(0)), seed=0)
                self.warmed.add(planner)
            c0 = time.process_time()
            res = p.solve(robot, scene, seed=0, stop=None if iterations is None else MaxIterations(iterations)).result
            out = {"makespan_s": res.makespan_s, "remaining": res.remaining, "calc_s": res.planning_time_s,
                   "cpu_s": time.process_time() - c0, "iterations": iterations, "options": opts or {}}
        self.data[key] = out
        if self.path:
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.data, indent=0))
            tmp.replace(self.path)
        print(key, {k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}, flush=True)
        return out


def quality_rows(run: Runner, args: argparse.Namespace) -> dict:
    """``rows[(setting, n)][family][column]`` = per-scene lists of makespans / remaining / calc."""
    robot = paper_robot()
    rows: dict = {}
    for dyn in [d for d in (False, True) if ("dynamic" if d else "static") in args.settings]:
        for n in args.sizes:
            key = f"{'dynamic' if dyn else 'static'}-{n}"
            rows[key] = {}
            for fam in HELD_OUT:
                cols: dict[str, list] = {}
                for i, sc in enumerate(scenes_for(robot, fam, n, args.scenes, dyn)):
                    base = f"{key}/{fam}/{i}"
                    names = list(DYNAMIC.items()) if dyn else [(c, c) for c in STATIC if c in args.columns]
                    for col, planner in names:
                        if args.wall_clock or (dyn and planner not in REPLAN_S):
                            opts, iters = None, None
                        else:
                            opts, iters = (replan_budget(planner, n), None) if dyn else work_budget(col, n, args)
                        if col == "long":
                            planner = "best"
                            if args.wall_clock:
                                opts = {"budget_s": args.long_s}
                        if col == "lb":
                            opts = {"lb_s": args.lb_s} if args.wall_clock else {"lb_dtime": args.lb_dtime}
                        cols.setdefault(col, []).append(run.run(f"{base}/{col}", robot, sc, planner, opts or None, iters))
                    if not dyn and set(STATIC) <= set(args.columns):  # the best-known reference: at least the best plan seen
                        seen = min(cols[c][-1]["makespan_s"] for c in STATIC if c != "lb")
                        cols["long"][-1] = {**cols["long"][-1], "makespan_s": seen}
                rows[key][fam] = cols
    return rows


def robot_rows(run: Runner, args: argparse.Namespace) -> dict:
    """``ppo`` and ``greedy`` on apple12 and random robots (static, held-out families)."""
    robots = [("apple12", load_robot("apple12"), n) for n in (50, 100)]
    robots += [(f"random #{s}", random_robot(np.random.default_rng(s), max_arms=2), 50) for s in range(args.random_robots)]
    out = {}
    for label, robot, n in robots:
        cols: dict[str, list] = {}
        for fam in HELD_OUT:
            for i, sc in enumerate(scenes_for(robot, fam, n, args.robot_scenes, False)):
                for planner in ("ppo", "greedy"):
                    cols.setdefault(planner, []).append(run.run(f"robot/{label}/{n}/{fam}/{i}/{planner}", robot, sc, planner))
        out[f"{label} ({robot.name}, {n} fruits)"] = cols
    return out


def _mean(xs: list[dict], k: str = "makespan_s") -> float:
    return float(np.mean([x[k] for x in xs]))


def column_means(rows: dict) -> str:
    """Per row, the mean of each column run (a part of a run, ``--columns``)."""
    lines = []
    for key, fams in rows.items():
        cols = {c for f in fams.values() for c in f}
        means = {c: _mean([x for f in fams.values() for x in f.get(c, [])]) for c in sorted(cols)}
        lines.append(f"{key}: " + ", ".join(f"{c} {m:.2f}" for c, m in means.items()))
    return "\n".join(lines) + "\n"


def markdown(rows: dict, robots: dict, args: argparse.Namespace, policy: str) -> str:
    """The docs section."""
    how = ("wall-clock budgets (a loaded machine buys fewer moves)" if args.wall_clock else
           f"work stops: best = the LNS iterations of {args.best_s:g} CPU-s, long = of {args.long_s:g} CPU-s, "
           f"ppo-search = the evaluations of {args.search_s:g} CPU-s, at the per-size rates measured on this machine "
           "(session 10, BEST_ITERS_PER_CPU_S, PPO_SEARCH_WORK_1S; the makespans do not depend on the "
           "load). A quieter core does that work in less CPU time: the CPU s column is what the plans took in this run")
    bound = f"{args.lb_s:g} s" if args.wall_clock else f"deterministic time {args.lb_dtime:g}, one worker"
    replans = ("at their own replan budgets (wall clock)" if args.wall_clock else
               "first plan and each replan at the LNS iterations of their registry budgets' CPU-s (REPLAN_S: "
               "best-replan 4 s / 0.5 s, ppo-search-replan 1 s / 0.3 s) at the row's size")
    lines = [SECTION, "", *measured_header("shared with other jobs; planning times may be inflated"),
             f"Policy `{policy}`. Held-out families (the policy never trained on them): {', '.join(HELD_OUT)}; "
             f"{args.scenes} scene(s) per family and row, seeds 3,000,000 + i. Budgets: {how}. long = `best` at "
             f"its long budget (at least the best plan seen); LB = CP-SAT's proven bound ({bound}). Dynamic "
             f"rows: the replanning planners, {replans}. Means over scenes.", "",
             "| row (mixed over held-out families) | ppo | ppo-search | greedy | best | long | LB | "
             "ppo/greedy | ppo/long | ppo-search/best | CPU s ppo-search / best | ppo calc wall / CPU (ms) | "
             "remaining ppo / greedy |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, fams in rows.items():
        allc = {c: [x for f in fams.values() for x in f[c]] for c in next(iter(fams.values()))}
        m = {c: _mean(v) for c, v in allc.items()}
        long_, lb = (f"{m['long']:.1f}", f"{m['lb']:.1f}") if "long" in m else ("-", "-")
        r_long = f"{m['ppo'] / m['long']:.3f}" if "long" in m else "-"
        lines.append(f"| {key} | {m['ppo']:.1f} | {m['ppo-search']:.1f} | {m['greedy']:.1f} | {m['best']:.1f} | "
                     f"{long_} | {lb} | {m['ppo'] / m['greedy']:.3f} | {r_long} | {m['ppo-search'] / m['best']:.3f} | "
                     f"{_mean(allc['ppo-search'], 'cpu_s'):.2f} / {_mean(allc['best'], 'cpu_s'):.2f} | "
                     f"{1e3 * _mean(allc['ppo'], 'calc_s'):.0f} / {1e3 * _mean(allc['ppo'], 'cpu_s'):.0f} | "
                     f"{_mean(allc['ppo'], 'remaining'):.2f} / "
                     f"{_mean(allc['greedy'], 'remaining'):.2f} |")
    lines += ["", "Per family, ppo / greedy (ppo / long for static rows):", "",
              "| row | " + " | ".join(HELD_OUT) + " |", "|---|" + "---|" * len(HELD_OUT)]
    for key, fams in rows.items():
        cells = []
        for f in HELD_OUT:
            c = fams[f]
            cell = f"{_mean(c['ppo']) / _mean(c['greedy']):.3f}"
            if "long" in c:
                cell += f" ({_mean(c['ppo']) / _mean(c['long']):.3f})"
            cells.append(cell)
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    lines += ["", "Other robots, without retraining (static, the same held-out families, "
              f"{args.robot_scenes} scene(s) each):", "", "| robot | ppo | greedy | ppo/greedy |", "|---|---|---|---|"]
    for label, c in robots.items():
        lines.append(f"| {label} | {_mean(c['ppo']):.1f} | {_mean(c['greedy']):.1f} | "
                     f"{_mean(c['ppo']) / _mean(c['greedy']):.3f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="25 and 50 fruits, 1 scene per family, short budgets")
    ap.add_argument("--sizes", default="25,50,100,200")
    ap.add_argument("--settings", default="static,dynamic", help="rows to run: static, dynamic or both (parts of one run)")
    ap.add_argument("--columns", default=",".join(STATIC), help="static columns to run (a part of a run: means only)")
    ap.add_argument("--robots", action=argparse.BooleanOptionalAction, default=True, help="the other robots' table")
    ap.add_argument("--scenes", type=int, default=2, help="scenes per held-out family and row")
    ap.add_argument("--long-s", type=float, default=30.0, help="long reference: best's work of this many CPU-s")
    ap.add_argument("--best-s", type=float, default=4.0, help="best column: its work of this many CPU-s")
    ap.add_argument("--search-s", type=float, default=1.0, help="ppo-search column: its work of this many CPU-s")
    ap.add_argument("--wall-clock", action="store_true", help="the planners' wall-clock budgets instead of work stops")
    ap.add_argument("--lb-s", type=float, default=5.0, help="with --wall-clock: CP-SAT's bound after this many seconds")
    ap.add_argument("--lb-dtime", type=float, default=10.0, help="CP-SAT's bound: its deterministic time, one worker")
    ap.add_argument("--random-robots", type=int, default=4)
    ap.add_argument("--robot-scenes", type=int, default=1)
    ap.add_argument("--policy", default=None, help="policy stem (default: the shipped policy)")
    ap.add_argument("--cache", default=None, help="JSON cache of every result (resume from it)")
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    if a.quick:
        a.sizes, a.scenes, a.long_s, a.lb_s, a.lb_dtime, a.random_robots = "25,50", 1, 6.0, 2.0, 2.0, 1
    a.sizes = [int(s) for s in str(a.sizes).split(",")]
    a.columns = [c for c in a.columns.split(",") if c]
    if not set(a.columns) <= set(STATIC):
        sys.exit(f"error: --columns takes some of {','.join(STATIC)}, got {','.join(a.columns)}")
    stem, meta = policy_meta(a.policy)
    seen = trained_families(meta)
    if seen & set(HELD_OUT) or not set(HELD_OUT) <= set(FAMILY_NAMES):
        sys.exit(f"error: policy {stem.name} was trained on {sorted(seen & set(HELD_OUT))}: not held out")
    run = Runner(Path(a.cache) if a.cache else None, a.policy)
    rows = quality_rows(run, a)
    robots = robot_rows(run, a) if a.robots else {}
    text = markdown(rows, robots, a, stem.name) if set(STATIC) <= set(a.columns) else column_means(rows)
    print(text)
    if a.write_docs:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
