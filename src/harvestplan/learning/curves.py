"""Training curves of a run as one PNG, from its ``eval.csv`` and SB3's ``progress.csv``.

    python -m harvestplan.learning.curves runs/cpu docs/img/training_cpu.png

One quantity per axis, each on its own scale: held-out static and dynamic makespan (s),
held-out remaining fruits (dynamic), training episode makespan (s) and return, and the PPO
losses (value, policy gradient, entropy) each in its own panel, since their scales differ by
orders of magnitude. Legends sit under their axes, clear of the data.
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path
from typing import Any

# (source, column, panel title, y label); source "eval" = eval.csv, "train" = progress.csv
PANELS: tuple[tuple[str, tuple[tuple[str, str], ...], str, str], ...] = (
    ("eval", (("eval_static_makespan_s", "static"), ("eval_dynamic_makespan_s", "dynamic")),
     "held-out makespan (greedy decoding)", "makespan (s)"),
    ("eval", (("eval_dynamic_remaining", "dynamic"),), "held-out remaining fruits", "fruits"),
    ("train", (("charts/makespan_s", "episode"),), "training episode makespan", "makespan (s)"),
    ("train", (("charts/episode_return", "episode"),), "training episode return", "return"),
    ("train", (("train/value_loss", "value"),), "value loss", "loss"),
    ("train", (("train/policy_gradient_loss", "policy gradient"),), "policy-gradient loss", "loss"),
    ("train", (("train/entropy_loss", "entropy"),), "entropy loss", "loss"),
    ("train", (("train/approx_kl", "approx. KL"),), "approximate KL divergence", "KL"),
)


def _read(path: Path) -> dict[str, list[float]]:
    cols: dict[str, list[float]] = {}
    if not path.exists():
        return cols
    with path.open() as fh:
        for row in csv.DictReader(fh):
            for k, v in row.items():
                try:
                    cols.setdefault(k, []).append(float(v) if v not in ("", None) else float("nan"))
                except ValueError:
                    cols.setdefault(k, []).append(float("nan"))
    return cols


def _series(data: dict[str, list[float]], step_key: str, key: str) -> tuple[list[float], list[float]]:
    """Steps and values of ``key`` where both are finite."""
    pairs = [(s, v) for s, v in zip(data.get(step_key, []), data.get(key, [])) if math.isfinite(s) and math.isfinite(v)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


def _panel(ax: Any, data: dict[str, list[float]], step_key: str, columns: tuple[tuple[str, str], ...],
           title: str, ylabel: str) -> bool:
    """Draw one panel; False when the run logged none of its columns."""
    drawn = False
    for (key, label), marker in zip(columns, ("o", "s")):
        xs, ys = _series(data, step_key, key)
        if xs:
            ax.plot(xs, ys, marker=marker if len(xs) < 60 else None, markersize=3, linewidth=1.0, label=label)
            drawn = True
    ax.set(title=title, xlabel="env steps", ylabel=ylabel)
    ax.grid(alpha=0.3)
    if drawn and len(columns) > 1:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=len(columns), fontsize=8, frameon=False)
    return drawn


def plot_run(run_dir: str | Path, out_png: str | Path) -> Path:
    """Write the curves of ``run_dir`` to ``out_png`` (atomically); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from harvestplan.plotting.gantt import save_figure

    run = Path(run_dir)
    ev = _read(run / "eval.csv")
    tb_dirs = sorted((run / "tb").glob("*"))
    prog = _read(tb_dirs[-1] / "progress.csv") if tb_dirs else {}
    sources = {"eval": (ev, "step"), "train": (prog, "time/total_timesteps")}
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5))
    for ax, (source, columns, title, ylabel) in zip(axes.flat, PANELS):
        data, step_key = sources[source]
        if not _panel(ax, data, step_key, columns, title, ylabel):
            ax.set_visible(False)
    fig.suptitle(f"training run {run.name}")
    fig.tight_layout()
    out = Path(out_png)
    save_figure(fig, out, dpi=90)
    return out


if __name__ == "__main__":
    plot_run(sys.argv[1], sys.argv[2])
