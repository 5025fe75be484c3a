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
    """Table 2: static makespans, ours beside the paper's."""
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
            calc = float(np.mean([r["metrics"]["planning_time_s"] for r in rs]))
            pp = paper.TABLE2.get(n, {}).get(p, {})
            p_ga = paper.TABLE2.get(n, {}).get("tao-ga", {}).get("mean")
            gaps = [g for g in (_gap(r, lb) for r in rs) if g is not None]
            rows.append([n, p, m.max(), m.min(), m.mean(), m.var(ddof=1) if len(m) > 1 else 0.0, calc,
                         float(np.mean(gaps)) if gaps else None,
                         m.mean() / ga_mean if ga_mean else None,
                         pp.get("mean"), pp.get("var"), pp.get("calc"),
                         pp["mean"] / p_ga if pp.get("mean") and p_ga else None])
        lbs = [v for k, v in lb.items() if k[1] == n and k[3] == "static"]
        if lbs:
            rows.append([n, "lower bound (cpsat)", max(lbs), min(lbs), float(np.mean(lbs)), None, None, None,
                         float(np.mean(lbs)) / ga_mean if ga_mean else None, None, None, None, None])
    rep.text("## Table 2: static environment\n\nMakespan (s) over the runs; calc = planning time (s); "
             "gap = mean % above the CP-SAT lower bound of the same layout; ratio = mean makespan / tao-ga's mean.")
    rep.table("table2_static", ["fruits", "planner", "max", "min", "mean", "var", "calc s", "gap to LB %",
                                "ratio to tao-ga", "paper mean", "paper var", "paper calc s", "paper ratio"], rows, 2)


def table3(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 3 (dynamic), Table 5 (energy) per round."""
    groups = _by(recs, "num_fruits", "planner", "layout_seed")
    planners = list(dict.fromkeys(r["job"]["planner"] for r in recs))
    rows, erows = [], []
    for n in cfg.paper_sizes:
        for rnd in range(cfg.rounds):
            for p in planners:
                rs = groups.get((n, p, rnd))
                if not rs:
                    continue
                m = rs[0]["metrics"]
                pv = paper.TABLE3.get(n, {}).get(p)
                pv = pv[rnd] if pv and rnd < len(pv) else (None, None, None)
                rows.append([n, "I II III IV V".split()[rnd], p, m["makespan_s"], pv[0], m["avg_time_per_attempt_s"], pv[1],
                             m["remaining"], pv[2], m["attempts"]])
                pe = paper.TABLE5.get(n, {}).get(p)
                erows.append([n, "I II III IV V".split()[rnd], p, m["energy_wh"], pe[rnd] if pe and rnd < len(pe) else None])
    rep.text(f"## Table 3: dynamic environment\n\nEach fruit needs two attempts with probability {cfg.p_two_attempts} "
             "(hidden from planners). tao-ga plans once and does not react to failures, as in the paper; "
             "tao-ga-replan and the online planners do.")
    rep.table("table3_dynamic", ["fruits", "round", "planner", "total s", "paper total s", "s per attempt",
                                 "paper s per attempt", "remaining", "paper remaining", "attempts"], rows)
    rep.text("## Table 5: energy per round (Wh)\n\nOur energy is the simulator's assumed model "
             "(docs/model.md); the paper measured its real robot.")
    rep.table("table5_energy", ["fruits", "round", "planner", "energy Wh", "paper energy Wh"], erows)


def table4(rep: Report, recs: list[Rec], cfg: SuiteConfig) -> None:
    """Table 4: per-pick breakdown of round II at 25 fruits (dynamic)."""
    rnd = 1 if cfg.rounds > 1 else 0
    picks = {}
    for r in recs:
        j = r["job"]
        if j["num_fruits"] == 25 and j["layout_seed"] == rnd and j["planner"] in ("tao-ga", "ppo"):
            picks[j["planner"]] = r["metrics"]["pick_times_s"]
    if not picks:
        return
    n_rows = max(max(len(v) for v in picks.values()), max(len(v) for v in paper.TABLE4.values()))
    rows = []
    for i in range(n_rows):
        row: list[Any] = [i + 1]
        for p in ("tao-ga", "ppo"):
            ours = picks.get(p, [])
            pp = paper.TABLE4[p]
            row += [ours[i][1] + 1 if i < len(ours) else None, ours[i][3] if i < len(ours) else None,
                    pp[i][0] if i < len(pp) else None, pp[i][1] if i < len(pp) else None]
        rows.append(row)
    summ = []
    for p in ("tao-ga", "ppo"):
        ours = [t[3] for t in picks.get(p, [])]
        pp = [t[1] for t in paper.TABLE4[p]]
        if ours:
            summ.append([p, len(ours), min(ours), float(np.median(ours)), max(ours), sum(t > 10 for t in ours),
                         len(pp), min(pp), float(np.median(pp)), max(pp), sum(t > 10 for t in pp)])
    rep.text(f"## Table 4: per-pick breakdown, round {'I II'.split()[rnd]}, 25 fruits, dynamic\n\n"
             "Picking time = from the moment the arm is ready for the pick to the end of its placement, waits included.")
    rep.table("table4_summary", ["planner", "attempts", "min s", "median s", "max s", "picks > 10 s",
                                 "paper attempts", "paper min", "paper median", "paper max", "paper > 10 s"], summ)
    rep.table("table4_picks", ["#", "tao-ga arm", "tao-ga s", "paper tao-ga arm", "paper tao-ga s",
                               "ppo arm", "ppo s", "paper ppo arm", "paper ppo s"], rows)


def figures(rep: Report, recs: list[Rec]) -> None:
    """Fig. 6 (end-effector paths) and Gantt charts, re-executed from the stored plans."""
    from harvestplan.plotting.gantt import plot_gantt
    from harvestplan.plotting.paths import plot_paths
    from harvestplan.sim.plan import Plan, execute_plan

    rep.text("## Fig. 6: end-effector paths, and Gantt charts (static, layout 0)")
    for r in recs:
        j = r["job"]
        if j["layout_seed"] != 0 or j["planner"] not in ("tao-ga", "ppo"):
            continue
        robot, scene = make_job_scene(Job(**j))
        res = execute_plan(robot, scene, Plan.from_lists(r["queues"]))
        tag = f"{j['planner']}_{j['num_fruits']}"
        title = f"{j['planner']}, {j['num_fruits']} fruits, layout 0 (one scene): makespan {res.makespan_s:.1f} s"
        rep.figure(f"fig6_paths_{tag}", plot_paths(res, robot, scene, title=title),
                   f"Paths, {j['planner']}, {j['num_fruits']} fruits")
        rep.figure(f"gantt_{tag}", plot_gantt(res, robot, title=title), f"Gantt chart, {j['planner']}, {j['num_fruits']} fruits")
