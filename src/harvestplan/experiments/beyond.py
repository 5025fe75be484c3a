"""Report sections beyond the paper: larger scenes, a 12-arm robot, failure rates, noise."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from harvestplan.experiments.report import Rec, Report, _gap, _lower_bounds, _mk


def _mean_table(recs: list[Rec], key: str) -> dict[tuple[float, str], tuple[float, float, float]]:
    """(x, planner) -> (mean makespan, mean remaining, mean calc) with x = job[key] or setting arg."""
    acc: dict[tuple[float, str], list[Rec]] = defaultdict(list)
    for r in recs:
        x: float = r["job"][key] if key != "setting" else float(r["job"]["setting"].partition(":")[2] or 0)
        acc[(x, r["job"]["planner"])].append(r)
    return {k: (float(np.mean([_mk(r) for r in v])), float(np.mean([r["metrics"]["remaining"] for r in v])),
                float(np.mean([r["metrics"]["planning_time_s"] for r in v]))) for k, v in acc.items()}


def _spread(recs: list[Rec], key: str, col: int) -> dict[tuple[float, str], tuple[float, int]]:
    """(x, planner) -> (standard deviation over scenes of makespan (col 0) or remaining (col 1), scenes)."""
    acc: dict[tuple[float, str], list[float]] = defaultdict(list)
    for r in recs:
        x: float = r["job"][key] if key != "setting" else float(r["job"]["setting"].partition(":")[2] or 0)
        acc[(x, r["job"]["planner"])].append(_mk(r) if col == 0 else float(r["metrics"]["remaining"]))
    return {k: (float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, len(v)) for k, v in acc.items()}


def _plot(rep: Report, name: str, recs: list[Rec], key: str, xlabel: str, caption: str, col: int = 0,
          ylabel: str = "mean makespan (s)") -> None:
    """One line per planner: the mean over scenes with error bars of one standard deviation."""
    import matplotlib.pyplot as plt

    table = _mean_table(recs, key)
    spread = _spread(recs, key, col)
    counts = sorted({n for _, n in spread.values()})
    fig, ax = plt.subplots(figsize=(6.5, 4.6))
    planners = list(dict.fromkeys(p for _, p in table))
    for p in planners:
        xs = sorted(x for x, q in table if q == p)
        ax.errorbar(xs, [table[(x, p)][col] for x in xs], yerr=[spread[(x, p)][0] for x in xs], marker="o",
                    markersize=4, capsize=3, linewidth=1.2, label=p)
    scenes = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    ax.set_title(f"{caption}\n{scenes} scenes per point; mean, error bars one standard deviation", fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=min(len(planners), 5), frameon=False)
    fig.tight_layout()
    rep.figure(name, fig, caption)


def _rows(table: dict) -> list[list[object]]:
    return [[x, p, *v] for (x, p), v in sorted(table.items(), key=lambda kv: (kv[0][0], kv[0][1]))]


def scale(rep: Report, recs: list[Rec]) -> None:
    """Makespan against fruit count, every planner, with gaps to the lower bound where known."""
    if not recs:
        return
    table = _mean_table(recs, "num_fruits")
    rep.text("## Beyond the paper: larger scenes\n\nStatic uniform scenes; mean over layouts.")
    rep.table("beyond_scale", ["fruits", "planner", "mean makespan s", "mean remaining", "mean calc s"], _rows(table), 2)
    _plot(rep, "beyond_scale", recs, "num_fruits", "fruits", "Makespan against the number of fruits")


def many_arm(rep: Report, recs: list[Rec]) -> None:
    """The 12-arm robot (6 beams x 2 arms): the same planners, no code change."""
    if not recs:
        return
    lb = _lower_bounds(recs)
    table = _mean_table(recs, "num_fruits")
    rows = []
    for (n, p), v in sorted(table.items(), key=lambda kv: (kv[0][0], kv[0][1])):
        gaps = [g for r in recs if r["job"]["num_fruits"] == n and r["job"]["planner"] == p
                for g in [_gap(r, lb)] if g is not None]
        rows.append([n, p, *v, float(np.mean(gaps)) if gaps else None])
    rep.text(f"## Beyond the paper: the {recs[0]['job']['robot']} robot\n\nA description file with 6 beams of 2 arms "
             "(src/harvestplan/robot/data/apple12.toml). The shipped PPO policy is trained for the 4-arm robot, so it is not run here.")
    rep.table("beyond_many_arm", ["fruits", "planner", "mean makespan s", "mean remaining", "mean calc s", "gap to LB %"], rows, 2)


def failure(rep: Report, recs: list[Rec]) -> None:
    """Makespan and remaining fruits against the per-attempt failure probability."""
    if not recs:
        return
    table = _mean_table(recs, "setting")
    rep.text("## Beyond the paper: per-attempt failure probability\n\nEach attempt fails independently with "
             "probability p (capped at 10 attempts per fruit); planners do not know which fruit will fail.")
    rep.table("beyond_failure", ["p fail", "planner", "mean makespan s", "mean remaining", "mean calc s"], _rows(table), 2)
    _plot(rep, "beyond_failure_makespan", recs, "setting", "per-attempt failure probability", "Makespan against failure rate")
    _plot(rep, "beyond_failure_remaining", recs, "setting", "per-attempt failure probability",
          "Remaining fruits against failure rate", col=1, ylabel="mean remaining fruits")


def noise(rep: Report, recs: list[Rec]) -> None:
    """Planners see noisy positions; the simulator uses the true ones."""
    if not recs:
        return
    table = _mean_table(recs, "setting")
    rep.text("## Beyond the paper: position noise\n\nPlanners see each coordinate with Gaussian noise of sigma metres; "
             "the robot meets the true fruit (fruits whose noisy position falls outside an arm's reach are "
             "still planned by the planners' view).")
    rep.table("beyond_noise", ["sigma m", "planner", "mean makespan s", "mean remaining", "mean calc s"], _rows(table), 3)
    _plot(rep, "beyond_noise", recs, "setting", "position noise sigma (m)", "Makespan against position noise")
