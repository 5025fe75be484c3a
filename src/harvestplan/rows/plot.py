"""Plots of row runs: fruit picked along the row, and throughput against the number of arms."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import harvestplan.plotting.style  # noqa: F401  (Agg backend)
from harvestplan.plotting.gantt import save_figure
from harvestplan.rows.result import RowResult
from harvestplan.scene.row import Row

HUMAN_FRUIT_PER_S = 0.83  # Pueyo Svoboda (UC Davis): a human picker, about 0.83 apples/s
COMMERCIAL_FRUIT_PER_S = 2500 / 3600  # a 6-arm commercial apple harvester, about 2,500 apples/h


def plot_row(result: RowResult, row: Row, path: str | Path | None = None, title: str = ""):  # noqa: ANN201
    """Fruit per metre along the row (all, picked) above the platform's position against time."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 6), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    bins = np.arange(0.0, row.length_m + 1.0, 1.0)
    ax1.hist(row.scene.positions_m[:, 0], bins=bins, color="#bab0ac", label="on the row")
    ax1.hist(result.picked_x_m, bins=bins, color="#59a14f", label="picked")
    ax1.set_ylabel("fruit per metre")
    ax1.legend(loc="upper right")
    ax1.set_title(title or result.summary(), fontsize=9)
    xs, ts = [], []
    if result.mode == "continuous" and len(result.platform_path):
        ts, xs = result.platform_path[:, 0].tolist(), result.platform_path[:, 1].tolist()  # the real path
    elif result.mode == "continuous":  # a result without its path (older records): the mean speed
        v = result.rule["speed_mps"]
        ts = [0.0, result.total_time_s]
        x0 = result.rule.get("start_x_m", 0.0)
        xs = [x0, x0 + v * result.total_time_s]
    for s in result.stops:
        xs += [s.platform_x_m, s.platform_x_m]
        ts += [s.arrive_s, s.arrive_s + s.dwell_s]
    ax2.plot(xs, ts, "-", color="#4e79a7", drawstyle="default")
    ax2.plot([s.platform_x_m for s in result.stops], [s.arrive_s for s in result.stops], ".", color="#4e79a7")
    ax2.set_xlabel("platform position along the row (m)")
    ax2.set_ylabel("time (s)")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


LABEL_GAP = 0.035  # design labels: this share of the y axis apart


def stack_above(ys: Sequence[float], gap: float, clear: float) -> np.ndarray:
    """Label heights for points at ``ys``: in the points' order from the lowest up, ``gap`` apart, the lowest
    ``clear`` above the highest point (so that the labels of one arm count never overlap each other or the lines)."""
    y = np.asarray(ys, float)
    out = np.empty_like(y)
    if y.size:
        out[np.argsort(y, kind="stable")] = float(y.max()) + clear + gap * np.arange(y.size)
    return out


def _label_designs(ax: Any, labels: Sequence[tuple[int, float, str, Any]]) -> None:
    """Each best design's name in a column above its arm count's points (lowest point, lowest label), with a leader line."""
    lo, hi = ax.get_ylim()
    for arms in sorted({a for a, *_ in labels}):
        here = [lab for lab in labels if lab[0] == arms]
        ys = stack_above([y for _, y, _, _ in here], LABEL_GAP * (hi - lo), 1.5 * LABEL_GAP * (hi - lo))
        for (a, y, name, colour), y_text in zip(here, ys, strict=True):
            ax.annotate(name, (a, y), xytext=(a, y_text), fontsize=7, color=colour, ha="center", va="bottom",
                        arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.5, "alpha": 0.5})


def plot_throughput_vs_arms(records: Sequence[dict[str, Any]], path: str | Path | None = None, title: str = ""):  # noqa: ANN201
    """Fruit per second against the number of arms: each design (dots, mean over row layouts) and,
    per (density, planner, mode), a line through the best design at each arm count (labelled).

    Args:
        records: Sweep table rows with ``design``, ``num_arms``, ``fruit_per_s``,
            ``density_per_m``, ``mode`` and ``planner``.
        path: PNG to write (atomically).
        title: Figure title.
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5))
    keys = sorted({(r["density_per_m"], r["planner"], r["mode"]) for r in records})
    cmap = plt.get_cmap("viridis")
    densities = sorted({k[0] for k in keys})
    styles = {"stop-and-go": ("-", "o"), "continuous": ("--", "s")}
    planners = sorted({k[1] for k in keys})
    labels: list[tuple[int, float, str, Any]] = []
    for key in keys:
        runs: dict[tuple[int, str], list[float]] = {}
        for r in records:
            if (r["density_per_m"], r["planner"], r["mode"]) == key:
                runs.setdefault((int(r["num_arms"]), str(r["design"])), []).append(float(r["fruit_per_s"]))
        means = {k: float(np.mean(v)) for k, v in runs.items()}  # mean over row layouts (seeds)
        best: dict[int, tuple[float, str]] = {}
        for (arms, design), fps in means.items():
            if fps > best.get(arms, (-1.0, ""))[0]:
                best[arms] = (fps, design)
        colour = cmap(0.85 * densities.index(key[0]) / max(1, len(densities) - 1))
        line, marker = styles.get(key[2], ("-.", "^"))
        if len(planners) > 1 and planners.index(key[1]) > 0:
            line = ":"
        ax.scatter([k[0] for k in means], list(means.values()), color=colour, s=14, alpha=0.5, marker=marker)
        xs = sorted(best)
        ax.plot(xs, [best[a][0] for a in xs], line, marker=marker, color=colour,
                label=f"{key[0]:g} fruit/m, {key[1]}, {key[2]} (best layout)")
        short = {"stop-and-go": "stop-go", "continuous": "cont."}.get(key[2], key[2])
        labels += [(a, best[a][0], f"{best[a][1]} {short}", colour) for a in xs]
    ax.axhline(HUMAN_FRUIT_PER_S, color="#e15759", ls="--", label="human picker 0.83/s")
    ax.axhline(COMMERCIAL_FRUIT_PER_S, color="#f28e2b", ls=":", label="6-arm commercial ~0.7/s")
    _label_designs(ax, labels)  # after the anchors: the gap is a share of the final y axis
    ax.set_xlabel("number of arms")
    ax.set_ylabel("fruit picked per second")
    ax.set_title(title or "throughput against the number of arms", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


FAMILY_STYLES = {("pace", -1.0): "-", ("dwell", 0.0): ":", ("dwell", 0.5): "--",  # speed-profile families (rows/profiles.py)
                 ("release", 0.0): "-.", ("clocked", 0.0): "-"}
FAMILY_MARKERS = {("clocked", 0.0): "x"}  # a family drawn with the style of another gets its own marker
FAMILY_LABELS = {("pace", -1.0): "continuous: pace profiles tried", ("dwell", 0.0): "continuous: dwell profiles, 1 mm creep",
                 ("dwell", 0.5): "continuous: dwell profiles, creep half a step",
                 ("release", 0.0): "continuous: release (stop-and-go's plans replayed)",
                 ("clocked", 0.0): "continuous: clocked (replayed on stop-and-go's clock)"}


def _families(cands: Sequence[dict[str, Any]]) -> dict[tuple[str, float], list[dict[str, Any]]]:
    """Candidates per (family, creep), each by ascending scale (one speed: by speed)."""
    out: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for x in cands:
        out.setdefault((str(x.get("family", "speed")), float(x.get("crawl_fraction", -1.0))), []).append(x)
    return {k: sorted(v, key=lambda x: (x.get("scale", 1.0), x["speed_mps"])) for k, v in out.items()}


def plot_mode_curves(records: Sequence[dict[str, Any]], path: str | Path | None = None, title: str = ""):  # noqa: ANN201
    """Per design, fruit/s against the share of reachable fruit picked: continuous motion's speed walk
    (lines, one per orchard and layout) and stop-and-go's tuned rule (markers), coloured by density.

    Args:
        records: Sweep job records (``jobs.jsonl``): ``job``, ``metrics`` and, for continuous
            jobs, ``candidates`` (the speeds the tuning tried, on the planner's model of the row).
        path: PNG to write (atomically).
        title: Figure title.
    """
    import matplotlib.pyplot as plt

    done = [r for r in records if "metrics" in r]
    designs = list(dict.fromkeys(r["job"]["design"] for r in done))
    densities = sorted({float(r["job"]["fruits_per_m"]) for r in done})
    planners = sorted({str(r["job"]["planner"]) for r in done})
    lines, marks = ("-", "--", ":", "-."), ("o", "^", "s", "D")
    cols = min(4, max(1, len(designs)))
    rows = -(-len(designs) // cols) if designs else 1
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.9 * rows + 0.6), squeeze=False, sharex=True)
    cmap = plt.get_cmap("viridis")

    def colour(d: float) -> Any:
        return cmap(0.85 * densities.index(d) / max(1, len(densities) - 1))

    for ax, design in zip(axes.flat, designs, strict=False):
        for r in (r for r in done if r["job"]["design"] == design):
            c, p = colour(float(r["job"]["fruits_per_m"])), planners.index(str(r["job"]["planner"])) % 4
            if r["job"]["mode"] == "continuous":
                for fam, cs in _families(r.get("candidates", [])).items():
                    ax.plot([x["share_of_reachable"] for x in cs], [x["fruit_per_s"] for x in cs],
                            FAMILY_STYLES.get(fam, lines[p]), color=c, lw=1, alpha=0.8, marker=FAMILY_MARKERS.get(fam, "."),
                            ms=4 if fam in FAMILY_MARKERS else 2)
            else:
                m = r["metrics"]
                ax.plot(m["share_of_reachable"], m["fruit_per_s"], marks[p], color=c, ms=5, mec="black", mew=0.5)
        ax.set_title(design, fontsize=9)
        ax.set_xlim(0.75, 1.01)  # the walk's fastest speeds go lower; the comparison lives above 75 %
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(designs):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("share of reachable picked", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("fruit/s", fontsize=8)
    handles = [plt.Line2D([], [], color=colour(d), lw=4, label=f"{d:g} fruit/m") for d in densities]
    cont = [_families(r.get("candidates", [])) for r in done if r["job"]["mode"] == "continuous"]
    fams = sorted({f for c in cont for f in c if f in FAMILY_STYLES})
    handles += [plt.Line2D([], [], color="grey", ls=FAMILY_STYLES[f], marker=FAMILY_MARKERS.get(f, ""), label=FAMILY_LABELS[f])
                for f in fams]
    for i, name in enumerate(planners):
        if any(f not in FAMILY_STYLES for c in cont for f in c):
            handles.append(plt.Line2D([], [], color="grey", ls=lines[i % 4], label=f"continuous, {name} (speeds tried)"))
        handles.append(plt.Line2D([], [], color="grey", marker=marks[i % 4], ls="", mec="black", label=f"stop-and-go, {name}"))
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 5), fontsize=7)
    fig.suptitle(title or "fruit/s against share picked: continuous speeds and stop-and-go", fontsize=10)
    fig.tight_layout(rect=(0, 0.6 / (2.9 * rows + 0.6) + 0.02, 1, 1))
    if path is not None:
        save_figure(fig, path)
    return fig
