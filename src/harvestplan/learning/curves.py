"""Training curves of a run as one PNG, from its ``eval.csv`` and SB3's ``progress.csv``.

    python -m harvestplan.learning.curves runs/cpu docs/img/training_cpu.png

Panels: held-out evaluation (static makespan, dynamic remaining fruits) per step; training
episode makespan and return; PPO losses (value, policy gradient, entropy).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path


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


def plot_run(run_dir: str | Path, out_png: str | Path) -> Path:
    """Write the curves of ``run_dir`` to ``out_png``; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run_dir)
    ev = _read(run / "eval.csv")
    tb_dirs = sorted((run / "tb").glob("*"))
    prog = _read(tb_dirs[-1] / "progress.csv") if tb_dirs else {}
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    if ev:
        ax[0].plot(ev["step"], ev["eval_static_makespan_s"], "o-", label="static makespan (s)")
        ax[0].plot(ev["step"], ev["eval_dynamic_makespan_s"], "s-", label="dynamic makespan (s)")
        a2 = ax[0].twinx()
        a2.plot(ev["step"], ev["eval_dynamic_remaining"], "r:", label="dynamic remaining")
        a2.set_ylabel("remaining fruits")
        ax[0].legend(loc="upper right", fontsize=8)
    ax[0].set(title="held-out evaluation (greedy decoding)", xlabel="env steps")
    steps = prog.get("time/total_timesteps", [])
    for key, label in (("charts/makespan_s", "episode makespan (s)"), ("charts/episode_return", "episode return")):
        if key in prog:
            ax[1].plot(steps, prog[key], label=label)
    ax[1].set(title="training episodes", xlabel="env steps")
    ax[1].legend(fontsize=8)
    for key in ("train/value_loss", "train/policy_gradient_loss", "train/entropy_loss"):
        if key in prog:
            ax[2].plot(steps, prog[key], label=key.split("/")[1])
    ax[2].set(title="PPO losses", xlabel="env steps")
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


if __name__ == "__main__":
    plot_run(sys.argv[1], sys.argv[2])
