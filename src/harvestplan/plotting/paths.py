"""The end effectors' paths over the canopy (the paper's Fig. 6), in the x-z plane."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.plotting.gantt import save_figure
from harvestplan.plotting.style import arm_colour
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult


def sample_paths(result: SimResult, num_samples: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Timed end-effector positions of every arm.

    Returns:
        ``(times_s [k], positions_m [A, k, 3])`` sampled uniformly over the run plus every event.
    """
    tr = result.trace
    if tr is None:
        raise ValueError("sample_paths needs a result with a recorded trace")
    times = np.union1d(np.linspace(0.0, max(result.makespan_s, 1e-9), num_samples), tr.event_times())
    pos = np.stack([tr.ee_position(a, times) for a in range(tr.num_arms)])
    return times, pos


def _mark_starts_and_order(ax: Any, result: SimResult, pos: np.ndarray, scene: Scene) -> None:
    """A square at each arm's start, and beside each fruit the arm's visit order (1 = its first pick)."""
    assert result.trace is not None
    for a in range(pos.shape[0]):
        ax.scatter([pos[a, 0, 0]], [pos[a, 0, 2]], marker="s", s=70, facecolor="white", edgecolor=arm_colour(a),
                   linewidth=2, zorder=4)
    order: dict[int, int] = {}
    for at in sorted(result.trace.attempts, key=lambda at: at.start_s):
        order[at.arm_id] = order.get(at.arm_id, 0) + 1
        x, _, z = scene.positions_m[at.fruit_id]
        label = str(order[at.arm_id]) if at.attempt_no <= 1 else f"{order[at.arm_id]}r"
        ax.annotate(label, (x, z), xytext=(4, 3 + 7 * (at.attempt_no - 1)), textcoords="offset points", fontsize=6.5,
                    color=arm_colour(at.arm_id), fontweight="bold", zorder=5)


def plot_paths(result: SimResult, robot: Robot, scene: Scene, path: str | Path | None = None, title: str = "") -> Any:
    """Draw each arm's end-effector path (x along the row, z height) over the fruits.

    Each arm starts at its white square; the number beside a fruit is the order in which that
    arm attempted it (``r`` marks a retry). Picked fruits are filled in the colour of the arm
    that picked them; fruits left on the tree are hollow; unreachable ones are grey crosses;
    the beams' height ranges are shaded.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    _, pos = sample_paths(result)
    assert result.trace is not None
    fig, ax = plt.subplots(figsize=(6.5, 7.4))
    for g in robot.groups:
        ax.axhspan(g.z_min_m, g.z_max_m, color="grey", alpha=0.05)
    for a, arm in enumerate(robot.arms):
        ax.plot(pos[a, :, 0], pos[a, :, 2], color=arm_colour(a), linewidth=1.0, alpha=0.85, label=arm.name)
    picked_by = {at.fruit_id: at.arm_id for at in result.trace.attempts if at.success}
    reach = [bool(v) for v in np.any(robot.reach_matrix(scene.positions_m), axis=1)]
    for f, (x, _, z) in enumerate(scene.positions_m):
        if f in picked_by:
            ax.scatter([x], [z], s=36, color=arm_colour(picked_by[f]), edgecolor="black", linewidth=0.4, zorder=3)
        elif reach[f]:
            ax.scatter([x], [z], s=36, facecolor="none", edgecolor="black", linewidth=0.8, zorder=3)
        else:
            ax.scatter([x], [z], s=30, marker="x", color="grey", zorder=3)
    _mark_starts_and_order(ax, result, pos, scene)
    ax.set_xlabel("x along the row (m)")
    ax.set_ylabel("z height (m)")
    ax.set_aspect("equal", adjustable="datalim")
    extra = [Line2D([], [], marker="s", linestyle="", markerfacecolor="white", markeredgecolor="black", label="start"),
             Line2D([], [], marker="o", linestyle="", color="grey", markeredgecolor="black", label="picked (arm colour)"),
             Line2D([], [], marker="o", linestyle="", markerfacecolor="none", markeredgecolor="black", label="left on tree")]
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + extra, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=4, fontsize=8, frameon=False)
    ax.set_title(title or f"end-effector paths, makespan {result.makespan_s:.1f} s")
    ax.text(0.01, 0.01, "numbers: each arm's visit order", transform=ax.transAxes, fontsize=7, color="#555555")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
