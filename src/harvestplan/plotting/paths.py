"""The end effectors' paths over the canopy (the paper's Fig. 6), in the x-z plane."""

from __future__ import annotations

from pathlib import Path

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


def plot_paths(result: SimResult, robot: Robot, scene: Scene, path: str | Path | None = None, title: str = ""):  # noqa: ANN201
    """Draw each arm's end-effector path (x along the row, z height) over the fruits.

    Picked fruits are filled in the colour of the arm that picked them; fruits left on the
    tree are hollow; unreachable ones are grey crosses.
    """
    import matplotlib.pyplot as plt

    _, pos = sample_paths(result)
    fig, ax = plt.subplots(figsize=(6.5, 7))
    for a, arm in enumerate(robot.arms):
        ax.plot(pos[a, :, 0], pos[a, :, 2], color=arm_colour(a), linewidth=1.0, alpha=0.85, label=arm.name)
    picked_by = {at.fruit_id: at.arm_id for at in result.trace.attempts if at.success}
    reach = robot.reach_matrix(scene.positions_m).any(axis=1)
    for f, (x, _, z) in enumerate(scene.positions_m):
        if f in picked_by:
            ax.scatter([x], [z], s=36, color=arm_colour(picked_by[f]), edgecolor="black", linewidth=0.4, zorder=3)
        elif reach[f]:
            ax.scatter([x], [z], s=36, facecolor="none", edgecolor="black", linewidth=0.8, zorder=3)
        else:
            ax.scatter([x], [z], s=30, marker="x", color="grey", zorder=3)
    for g in robot.groups:
        ax.axhspan(g.z_min_m, g.z_max_m, color="grey", alpha=0.05)
    ax.set_xlabel("x along the row (m)")
    ax.set_ylabel("z height (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"end-effector paths, makespan {result.makespan_s:.1f} s")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
