"""Turn experiment results into the reproduction report: Markdown + CSV + PNG.

Each table puts our numbers and the paper's in adjacent columns, with the ratios the
comparison rests on (a planner's makespan over tao-ga's, ours and the paper's), and our
stronger planners as extra rows.
"""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.experiments import paper
from harvestplan.experiments.jobs import Job, make_job_scene
from harvestplan.experiments.suite import SuiteConfig
from harvestplan.util.files import atomic_write_text

Rec = dict[str, Any]

# The paper's row each of our planners is compared against (Tables 2, 3, 5).
PAPER_ROW = {"random": "random", "tao-ga": "tao-ga", "tao-ga-coop": "tao-ga", "ppo-paper": "ppo",
             "ppo-paper-sampled": "ppo", "ppo": "ppo"}
METHODS = {
    "random": "uniformly random valid decisions",
    "tao-ga": "GA of [32], MTSP fitness (no sibling avoidance, no beam pushing); paper's GA parameters",
    "tao-ga-coop": "GA of [32], fitness = [32]'s cooperation rules run by the simulator kernel; paper's GA parameters",
    "ppo-paper": "PPO, paper's method ({steps} steps): Fig. 4 net on the game's S_k, pure PPO, Table 1, eq. 12, "
                 "curriculum; argmax",
    "ppo-paper-sampled": "PPO, paper's method ({steps} steps), actions sampled (seed = run)",
    "ppo": "harvestplan's policy (per-fruit attention on exact simulator timings; {recipe}): not the paper's method",
    "ppo-best-of-k": "harvestplan's policy, best of 8 rollouts",
    "greedy": "earliest grasp end, simulator-timed (ours)",
    "tao-ga-replan": "tao-ga replanning after failures (ours)",
    "best": "best-known plan: greedy/GA/LNS search at the suite's stop (ours)",
    "best-replan": "best, replanning after failures (ours)",
    "cpsat": "CP-SAT on a relaxation, its deterministic time at the suite's stop (ours)",
}


def paper_method_steps() -> int | None:
    """Env steps of the shipped paper's-method policy (``None`` when none ships)."""
    import json

    from harvestplan.learning.game_obs import paper_method_policy_path

    js = paper_method_policy_path().with_suffix(".json")
    return int(json.loads(js.read_text(encoding="utf-8")).get("step", 0)) if js.exists() else None


def policy_recipe(meta: dict[str, Any]) -> str:
    """How a policy file was made, oldest step first, read from its metadata (``config`` and ``parent`` lineage)."""
    chain: list[str] = []
    node: dict[str, Any] | None = {"config": meta.get("config", {}), "step": meta.get("step", 0),
                                   "expert_round": meta.get("expert_best_round", meta.get("expert_round")),
                                   "parent": meta.get("parent")}
    while node:
        cfg = node.get("config") or {}
        preset = cfg.get("preset", node.get("preset"))
        teacher = cfg.get("bc", {}).get("teacher", node.get("teacher", ""))
        if preset == "cpu-pilot" or node.get("expert_round") is not None:
            chain.append(f"{node.get('expert_round') or 0} rounds of rollout expert iteration (DAgger, 10-200 fruits, "
                         "several robots)")
        else:
            ppo = cfg.get("ppo", {})
            head = f"{teacher.upper()} cloning, " if teacher else ""
            tail = f", gamma {ppo['gamma']:g}, lr {ppo['learning_rate']:g}" if ppo else ""
            chain.append(f"{head}{int(node.get('step', 0)) / 1000:g} k PPO steps{tail}")
        node = node.get("parent")
    return ", then ".join(reversed(chain))


def shipped_policy_recipe() -> str:
    """:func:`policy_recipe` of the shipped ``ppo`` policy (``?`` when none ships)."""
    import json

    from harvestplan.learning.policy_files import shipped_policy_path

    js = shipped_policy_path().with_suffix(".json")
    return policy_recipe(json.loads(js.read_text(encoding="utf-8"))) if js.exists() else "?"


def method_label(planner: str) -> str:
    """What made a row: the planner's method, with the policies' step counts and recipe read from their files."""
    steps = paper_method_steps() if planner.startswith("ppo-paper") else None
    recipe = shipped_policy_recipe() if planner == "ppo" else ""
    return METHODS.get(planner, planner).format(steps=f"{steps:,}" if steps is not None else "?", recipe=recipe)


def _fmt(v: Any, nd: int = 1) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


class Report:
    """Accumulates Markdown sections and writes CSV/PNG files into ``folder``."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.parts: list[str] = []
        self.files: list[Path] = []

    def text(self, s: str) -> None:
        """Append a paragraph."""
        self.parts.append(s.strip() + "\n")

    def table(self, name: str, headers: list[str], rows: list[list[Any]], nd: int = 1) -> None:
        """Append a Markdown table and write it as ``name.csv``."""
        md = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
        md += ["| " + " | ".join(_fmt(v, nd) for v in r) + " |" for r in rows]
        self.parts.append("\n".join(md) + f"\n\n(CSV: `{name}.csv`)\n")
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(headers)
        w.writerows(rows)
        path = self.folder / f"{name}.csv"
        atomic_write_text(path, buf.getvalue())
        self.files.append(path)

    def figure(self, name: str, fig: Any, caption: str) -> None:
        """Save a matplotlib figure as ``name.png`` and link it."""
        from harvestplan.plotting.gantt import save_figure

        path = self.folder / f"{name}.png"
        save_figure(fig, path)
        self.files.append(path)
        self.parts.append(f"![{caption}]({name}.png)\n\n*{caption}*\n")

    def write(self, header: str) -> Path:
        """Write ``report.md``."""
        path = self.folder / "report.md"
        atomic_write_text(path, header.strip() + "\n\n" + "\n".join(self.parts))
        return path


def _by(recs: list[Rec], *fields: str) -> dict[tuple, list[Rec]]:
    out: dict[tuple, list[Rec]] = defaultdict(list)
    for r in recs:
        out[tuple(r["job"][f] for f in fields)].append(r)
    return out


def _mk(r: Rec) -> float:
    return float(r["metrics"]["makespan_s"])


def _lower_bounds(recs: list[Rec]) -> dict[tuple, float]:
    lb: dict[tuple, float] = {}
    for r in recs:
        if r.get("lower_bound_s") is not None:
            k = (r["job"]["robot"], r["job"]["num_fruits"], r["job"]["layout_seed"], r["job"]["setting"])
            lb[k] = max(lb.get(k, 0.0), float(r["lower_bound_s"]))
    return lb


def _gap(r: Rec, lb: dict[tuple, float]) -> float | None:
    k = (r["job"]["robot"], r["job"]["num_fruits"], r["job"]["layout_seed"], r["job"]["setting"])
    return 100.0 * (_mk(r) / lb[k] - 1.0) if k in lb and lb[k] > 0 else None


def table2(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 2: static makespans over runs on one layout (the paper's protocol), ours beside the paper's."""
    lb = _lower_bounds(recs)
    groups = _by(recs, "num_fruits", "planner")
    rows = []
    for n in cfg.paper_sizes:
        ga = [_mk(r) for r in groups.get((n, "tao-ga"), [])]
        ga_mean = float(np.mean(ga)) if ga else None
        for p in dict.fromkeys(r["job"]["planner"] for r in recs):
            rs = groups.get((n, p))
            if not rs:
                continue
            m = np.array([_mk(r) for r in rs])
            calc = float(np.median([r["metrics"]["planning_time_s"] for r in rs]))  # a worker's first run compiles
            prow = PAPER_ROW.get(p)
            pp: dict[str, Any] = dict(paper.TABLE2.get(n, {}).get(prow, {})) if prow else {}
            p_ga = paper.TABLE2[n]["tao-ga"]["mean"] if "tao-ga" in paper.TABLE2.get(n, {}) else None
            gaps = [g for g in (_gap(r, lb) for r in rs) if g is not None]
            rows.append([n, p, method_label(p), m.max(), m.min(), m.mean(), m.var(ddof=1) if len(m) > 1 else 0.0,
                         m.var(), calc, float(np.mean(gaps)) if gaps else None,
                         m.mean() / ga_mean if ga_mean else None, prow or "-",
                         pp.get("mean"), pp.get("var"), pp.get("calc"),
                         pp["mean"] / p_ga if pp.get("mean") and p_ga else None])
        lbs = [v for k, v in lb.items() if k[1] == n and k[3] == "static"]
        if lbs:
            rows.append([n, "lower bound (cpsat)", "proven lower bound of the layout", max(lbs), min(lbs),
                         float(np.mean(lbs)), None, None, None, None, float(np.mean(lbs)) / ga_mean if ga_mean else None,
                         None, None, None, None, None])
    rep.text(f"## Table 2: static environment, the paper's protocol\n\nAs the paper states it: each layout run "
             f"{cfg.runs} times ({cfg.table2_layouts} layout per size, layout seed 0). What varies between the runs is "
             "only the planner's seed (the GA's population and operators, the random planner's choices, the sampled "
             "policy's actions); deterministic planners (argmax policies, greedy, cpsat) repeat the same makespan, "
             "so their variance is 0. Makespan (s); var (n-1) is the sample variance, var (n) the population "
             "variance (the paper does not say which it used; both fit its tao-ga and ppo rows, neither fits its "
             "random rows, see the departures below); calc = median planning time (s; kernels are compiled before "
             f"the clock starts; anytime planners stop at the suite's `{cfg.stop}`, a work budget, so the makespans do "
             "not depend on the machine or its load); gap = % above the CP-SAT lower "
             "bound of the layout; ratio = mean / tao-ga's mean; paper row = the paper's row compared against.")
    rep.table("table2_static", ["fruits", "planner", "method", "max", "min", "mean", "var (n-1)", "var (n)", "calc s",
                                "gap to LB %", "ratio to tao-ga", "paper row", "paper mean", "paper var",
                                "paper calc s", "paper ratio"], rows, 2)


def table2_layouts(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 2b: each planner once on each of several layouts (generalisation over layouts)."""
    groups = _by(recs, "num_fruits", "planner")
    rows = []
    for n in cfg.paper_sizes:
        ga = [_mk(r) for r in groups.get((n, "tao-ga"), [])]
        for p in dict.fromkeys(r["job"]["planner"] for r in recs):
            rs = groups.get((n, p))
            if not rs:
                continue
            m = np.array([_mk(r) for r in rs])
            rows.append([n, p, len(m), m.max(), m.min(), m.mean(), m.var(ddof=1) if len(m) > 1 else 0.0,
                         float(np.mean([r["metrics"]["planning_time_s"] for r in rs])),
                         m.mean() / np.mean(ga) if ga else None])
    rep.text(f"## Table 2b: static environment, {cfg.runs} different layouts once each\n\nLayout seed = run "
             "index, planner seed = run index; the spread here is mostly the layouts'.")
    rep.table("table2b_layouts", ["fruits", "planner", "layouts", "max", "min", "mean", "var (n-1)", "calc s",
                                  "ratio to tao-ga"], rows, 2)


def _round(r: Rec) -> int:
    """Table 3's round of a job: its failure draw (``retries:P#r``; no ``#`` is round 0)."""
    _, _, draw = r["job"]["setting"].partition("#")
    return int(draw) if draw else 0


def table3(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 3 (dynamic), Table 5 (energy) per round."""
    groups: dict[tuple, list[Rec]] = defaultdict(list)
    for r in recs:
        groups[(r["job"]["num_fruits"], r["job"]["planner"], _round(r))].append(r)
    planners = list(dict.fromkeys(r["job"]["planner"] for r in recs))
    rows, erows = [], []
    for n in cfg.paper_sizes:
        for rnd in range(cfg.rounds):
            for p in planners:
                rs = groups.get((n, p, rnd))
                if not rs:
                    continue
                m, em = rs[0]["metrics"], rs[0].get("energy_motion_wh", {})
                prow = PAPER_ROW.get(p)
                rounds = paper.TABLE3.get(n, {}).get(prow, []) if prow else []
                pv: tuple[float | None, float | None, int | None] = (rounds[rnd] if rnd < len(rounds)
                                                                      else (None, None, None))
                name = "I II III IV V".split()[rnd]
                rows.append([n, name, p, m["makespan_s"], pv[0], m["avg_time_per_attempt_s"], pv[1],
                             m["remaining"], pv[2], m["attempts"]])
                pe = paper.TABLE5.get(n, {}).get(prow) if prow else None
                erows.append([n, name, p, m["energy_wh"], em.get("total"), em.get("motion"), em.get("x"), em.get("y"),
                              em.get("z"), 100.0 * em["motion"] / em["total"] if em.get("total") else None,
                              pe[rnd] if pe and rnd < len(pe) else None])
    rep.text(f"## Table 3: dynamic environment, the paper's protocol\n\nAs the paper states it: three tests on "
             f"each layout (layout seed 0 per size). Each fruit needs two attempts with probability "
             f"{cfg.p_two_attempts} (hidden from planners); what varies between rounds is which fruits need a second "
             "attempt (failure draw = round) and the planner's seed. tao-ga and tao-ga-coop plan once and do not "
             "react to failures, as in the paper; tao-ga-replan and the online planners do.")
    rep.table("table3_dynamic", ["fruits", "round", "planner", "total s", "paper total s", "s per attempt",
                                 "paper s per attempt", "remaining", "paper remaining", "attempts"], rows)
    rep.text("## Table 5: energy per round (Wh)\n\nTwo assumed models (docs/model.md, \"Energy\"); the paper "
             "measured its real robot. *base model*: 1600 W base power over the makespan plus axis and gripper "
             "power while they work (about 86 % of it follows the makespan). *motion-visible model* "
             "(`sim/energy.py`): per-axis work of every trapezoidal move (acceleration and braking, friction, "
             "lifting the beams) plus a small standby and holding power; *motion* is its motion part, split by axis, "
             "the part where the paper's mechanism (less mutual avoidance, less wasted motion) would show.")
    rep.table("table5_energy", ["fruits", "round", "planner", "base model Wh", "motion-visible Wh", "motion Wh",
                                "x Wh", "y Wh", "z Wh", "motion %", "paper energy Wh"], erows, 2)


def table4(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 4: per-pick breakdown of round II at 25 fruits (dynamic), with the split into motion and waits."""
    rnd = 1 if cfg.rounds > 1 else 0
    recs25 = [r for r in recs if r["job"]["num_fruits"] == 25 and _round(r) == rnd]
    picks = {r["job"]["planner"]: r["metrics"]["pick_times_s"] for r in recs25}
    if not picks:
        return
    split = []
    for r in recs25:
        b = r.get("pick_breakdown") or []
        if not b:
            continue
        long = [x for x in b if x["pick_s"] > 10.0]
        waits = {k: sum(x[k] for x in b) for k in b[0] if k.startswith("wait_")}
        split.append([r["job"]["planner"], len(b), float(np.mean([x["pick_s"] for x in b])), len(long),
                      sum(x["pick_s"] for x in b), sum(x["motion_s"] for x in b), sum(x["gripper_s"] for x in b),
                      sum(x["avoid_s"] for x in b), *waits.values(),
                      float(np.mean([sum(x[k] for k in waits) + x["avoid_s"] for x in long])) if long else None])
    wait_cols = [k[5:-2] for k in (recs25[0].get("pick_breakdown") or [{}])[0] if k.startswith("wait_")]
    for p in ("tao-ga", "ppo"):
        pp = [t[1] for t in paper.TABLE4[p]]
        split.append([f"paper: {p}", len(pp), float(np.mean(pp)), sum(t > 10 for t in pp), sum(pp)]
                     + [None] * (4 + len(wait_cols)))
    rep.text(f"## Table 4: per-pick breakdown, round {'I II'.split()[rnd]}, 25 fruits, dynamic\n\n"
             "Picking time = from the moment the arm is ready for the pick to the end of its placement, waits "
             "included. The split (sums over the round's picks, s; from the simulator's trace, `sim/breakdown.py`): "
             "motion = approach + extend + retract, gripper = grasp + place (fixed 5 s a pick), avoid = pushed aside "
             "by another arm or beam, then each wait cause; the last column is the mean interference time (waits "
             "+ avoid) of the picks over 10 s. The paper's text says 13 (tao-ga) and 6 (ours) picks over 10 s; its "
             "table lists 12 and 7.")
    rep.table("table4_split", ["planner", "attempts", "mean pick s", "picks > 10 s", "sum pick s", "motion s",
                               "gripper s", "avoid s", *[f"wait {c} s" for c in wait_cols],
                               "interference s per pick > 10 s"], split, 1)
    n_rows = max(max(len(v) for v in picks.values()), max(len(v) for v in paper.TABLE4.values()))
    shown = [p for p in ("tao-ga", "ppo-paper", "ppo") if p in picks]
    rows = []
    for i in range(n_rows):
        row: list[Any] = [i + 1]
        for p in shown:
            ours = picks.get(p, [])
            row += [ours[i][1] + 1 if i < len(ours) else None, ours[i][3] if i < len(ours) else None]
        for p in ("tao-ga", "ppo"):
            paper_picks = paper.TABLE4[p]
            row += [paper_picks[i][0] if i < len(paper_picks) else None,
                    paper_picks[i][1] if i < len(paper_picks) else None]
        rows.append(row)
    rep.table("table4_picks", ["#", *[f"{p} {c}" for p in shown for c in ("arm", "s")],
                               "paper tao-ga arm", "paper tao-ga s", "paper ppo arm", "paper ppo s"], rows)


def figures(rep: Report, recs: list[Rec]) -> None:
    """Fig. 6 (end-effector paths) and Gantt charts, re-executed from the stored plans."""
    from harvestplan.plotting.gantt import plot_gantt
    from harvestplan.plotting.paths import plot_paths
    from harvestplan.sim.plan import Plan, execute_plan

    rep.text("## Fig. 6: end-effector paths, and Gantt charts (static, layout 0)")
    for r in recs:
        j = r["job"]
        if j["layout_seed"] != 0 or j["planner_seed"] != 0 or j["planner"] not in ("tao-ga", "ppo-paper", "ppo"):
            continue
        robot, scene = make_job_scene(Job(**j))
        res = execute_plan(robot, scene, Plan.from_lists(r["queues"]))
        tag = f"{j['planner']}_{j['num_fruits']}"
        title = f"{j['planner']}, {j['num_fruits']} fruits, layout 0 (one scene): makespan {res.makespan_s:.1f} s"
        rep.figure(f"fig6_paths_{tag}", plot_paths(res, robot, scene, title=title),
                   f"Paths, {j['planner']}, {j['num_fruits']} fruits")
        rep.figure(f"gantt_{tag}", plot_gantt(res, robot, title=title), f"Gantt chart, {j['planner']}, {j['num_fruits']} fruits")
