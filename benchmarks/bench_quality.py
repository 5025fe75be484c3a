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
``PPO_SEARCH_WORK_1S``: ppo-search's options at 1 CPU-s, docs/benchmarks.md), so the static table is the same on any
machine and under any load; the CPU each plan took is printed beside it. The dynamic rows'
replanning planners keep their own (wall-clock) replan budgets.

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
from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.planners.stop import MaxIterations  # noqa: E402
from harvestplan.robot.description import Robot  # noqa: E402
from harvestplan.robot.generators import random_robot  # noqa: E402
from harvestplan.robot.io import (
    load_robot,  # noqa: E402
    paper_robot,  # noqa: E402
)
from harvestplan.scene.families import FAMILY_NAMES  # noqa: E402
from harvestplan.scene.generators import make_scene, with_retries  # noqa: E402

SECTION = "## Plan quality on held-out families"
FIRST_SEED = 3_000_000
HELD_OUT = ("overlap", "one-side", "bottom-heavy", "dense")
STATIC = ("ppo", "ppo-search", "greedy", "best", "long", "lb")
DYNAMIC = {"ppo": "ppo", "ppo-search": "ppo-search-replan", "greedy": "greedy", "best": "best-replan"}
# Work per CPU second on the project's 2-core VM (one core), re-measured in session 9 (16:30-16:34 UTC,
# on the faster kernel (util/jit.borrow) and best's 3-start race above 60 fruits; load average 2-8;
# docs/benchmarks.md, "Session 9 (issue 11, learn)", round 2) as in session 6: benchmarks/bench_search_work.py
# on the benchmark's held-out scenes (1 per family) at two work levels per planner and size, the CPU
# per plan fitted as fixed cost + cost per unit of work. best's LNS iterations such that the whole
# call (its starts included) takes 4 CPU-s: 0.94 / 1.69 / 2.40 / 4.08 ms per iteration at 25 / 50 /
# 100 / 200 fruits, so 4,255 / 2,272 / 1,658 / 906 iterations (session 6: 1,460 / 750 / 450 / 180).
# Between and beyond the sizes: log-log interpolation.
BEST_ITERS_PER_CPU_S = {25: 1060.0, 50: 570.0, 100: 415.0, 200: 225.0}
# ppo-search's work of 1 CPU-s per size, the policy rollouts included: sampled batches (2 at 25 fruits,
# 1 at 50, none at 100 and above), a race of the best distinct rollouts (race_share), local-search
# evaluations, and at 50 fruits kicks (the policy resamples the best plan's tail; session 9, chosen on
# the training families' validation scenes). Session 9, round 2: the session-6 / round-1 options cost
# 0.36 / 0.55 / 0.30 / 0.27 CPU-s at 25 / 50 / 100 / 200 fruits on the faster kernel; their work
# (evaluations, and kicks at 50) is scaled by 3.25 / 1.99 / 4.26 / 7.35 to 1 CPU-s (fixed costs
# 0.08 / 0.10 / 0.09 / 0.16 s: the rollouts). At 100 fruits one sampled batch now fits (0.21 CPU-s):
# a race of 8 starts on 60 % of 31,800 evaluations, chosen on the validation scenes over the previous
# options (1.0039 x best 4 s) and best's greedy starts joining the race (greedy_starts; a tie).
PPO_SEARCH_WORK_1S = {
    25: {"max_evaluations": 104000, "sample_batches": 2, "starts": 4, "race_share": 0.4},
    50: {"max_evaluations": 13900, "sample_batches": 1, "starts": 8, "race_share": 0.6, "kicks": 8, "kick_moves": 2000},
    100: {"max_evaluations": 31800, "sample_batches": 1, "starts": 8, "race_share": 0.6},
    200: {"max_evaluations": 22000, "sample_batches": 0, "starts": 2, "race_share": 0.4},
}


def per_cpu_s(table: dict[int, float], n: int) -> float:
    """The table's rate at ``n`` fruits (log-log interpolation; the end slopes beyond it)."""
    xs = sorted(table)
    i = min(max(int(np.searchsorted(xs, n)), 1), len(xs) - 1)
    x0, x1 = xs[i - 1], xs[i]
    slope = np.log(table[x1] / table[x0]) / np.log(x1 / x0)
    return float(table[x0] * (n / x0) ** slope)


def work_budget(col: str, n: int, args: argparse.Namespace) -> tuple[dict, int | None]:
    """Planner options and stop iterations of a static column at ``n`` fruits (work stops)."""
    if col == "best":
        return {}, max(1, round(args.best_s * per_cpu_s(BEST_ITERS_PER_CPU_S, n)))
    if col == "long":
        return {}, max(1, round(args.long_s * per_cpu_s(BEST_ITERS_PER_CPU_S, n)))
    if col == "ppo-search":
        work = PPO_SEARCH_WORK_1S[min(PPO_SEARCH_WORK_1S, key=lambda m: abs(np.log(m / n)))]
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


class Runner:
    """Runs planners on scenes, caching each result in a JSON file (resumable)."""

    def __init__(self, cache: Path | None, policy: str | None) -> None:
        self.path = cache
        self.data = json.loads(cache.read_text()) if cache and cache.exists() else {}
        self.pol = {"policy": policy} if policy else {}
        self.warmed: set[str] = set()

    def run(self, key: str, robot: Robot, scene, planner: str, opts: dict | None = None,  # noqa: ANN001
            iterations: int | None = None) -> dict:
        if key in self.data and self.data[key].get("options", opts or {}) == (opts or {}):
            return self.data[key]  # a cached result of other options (an older PPO_SEARCH_WORK_1S) is run again
        learned = planner.startswith("ppo")
        if planner == "lb":
            from harvestplan.planners.cpsat import lower_bound

            out = {"makespan_s": float(lower_bound(robot, scene.public(), time_limit_s=opts["lb_s"]).lower_bound_s)}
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
                    names = list(DYNAMIC.items()) if dyn else [(c, c) for c in STATIC]
                    for col, planner in names:
                        opts, iters = (None, None) if dyn or args.wall_clock else work_budget(col, n, args)
                        if col == "long":
                            planner = "best"
                            if args.wall_clock:
                                opts = {"budget_s": args.long_s}
                        if col == "lb":
                            opts = {"lb_s": args.lb_s}
                        cols.setdefault(col, []).append(run.run(f"{base}/{col}", robot, sc, planner, opts or None, iters))
                    if not dyn:  # the best-known reference is at least the best plan seen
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


def markdown(rows: dict, robots: dict, args: argparse.Namespace, policy: str) -> str:
    """The docs section."""
    how = ("wall-clock budgets (a loaded machine buys fewer moves)" if args.wall_clock else
           f"work stops: best = the LNS iterations of {args.best_s:g} CPU-s, long = of {args.long_s:g} CPU-s, "
           f"ppo-search = the evaluations of {args.search_s:g} CPU-s, at the per-size rates measured on this machine "
           "(session 9, BEST_ITERS_PER_CPU_S, PPO_SEARCH_WORK_1S; the static makespans do not depend on the "
           "load). A quieter core does that work in less CPU time: the CPU s column is what the plans took in this run")
    lines = [SECTION, "", *measured_header("shared with other jobs; planning times may be inflated"),
             f"Policy `{policy}`. Held-out families (the policy never trained on them): {', '.join(HELD_OUT)}; "
             f"{args.scenes} scene(s) per family and row, seeds 3,000,000 + i. Budgets: {how}. long = `best` at "
             f"its long budget (at least the best plan seen); LB = CP-SAT's proven bound ({args.lb_s:g} s). Dynamic "
             "rows: the replanning planners at their own replan budgets. Means over scenes.", "",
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
    ap.add_argument("--robots", action=argparse.BooleanOptionalAction, default=True, help="the other robots' table")
    ap.add_argument("--scenes", type=int, default=2, help="scenes per held-out family and row")
    ap.add_argument("--long-s", type=float, default=30.0, help="long reference: best's work of this many CPU-s")
    ap.add_argument("--best-s", type=float, default=4.0, help="best column: its work of this many CPU-s")
    ap.add_argument("--search-s", type=float, default=1.0, help="ppo-search column: its work of this many CPU-s")
    ap.add_argument("--wall-clock", action="store_true", help="the planners' wall-clock budgets instead of work stops")
    ap.add_argument("--lb-s", type=float, default=5.0)
    ap.add_argument("--random-robots", type=int, default=4)
    ap.add_argument("--robot-scenes", type=int, default=1)
    ap.add_argument("--policy", default=None, help="policy stem (default: the shipped policy)")
    ap.add_argument("--cache", default=None, help="JSON cache of every result (resume from it)")
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    if a.quick:
        a.sizes, a.scenes, a.long_s, a.lb_s, a.random_robots = "25,50", 1, 6.0, 2.0, 1
    a.sizes = [int(s) for s in str(a.sizes).split(",")]
    stem, meta = policy_meta(a.policy)
    seen = trained_families(meta)
    if seen & set(HELD_OUT) or not set(HELD_OUT) <= set(FAMILY_NAMES):
        sys.exit(f"error: policy {stem.name} was trained on {sorted(seen & set(HELD_OUT))}: not held out")
    run = Runner(Path(a.cache) if a.cache else None, a.policy)
    rows = quality_rows(run, a)
    robots = robot_rows(run, a) if a.robots else {}
    text = markdown(rows, robots, a, stem.name)
    print(text)
    if a.write_docs:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
