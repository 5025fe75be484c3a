"""An animated GIF of the arms working through a plan (front view, x along the row, z height)."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.plotting.style import arm_colour
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim.metrics import SimResult
from harvestplan.util.files import atomic_write_bytes


def _fruit_states(result: SimResult, num_fruits: int, t: float) -> np.ndarray:
    """Per fruit at time ``t``: 0 on the tree, 1 picked (after its grasp), 2 being attempted."""
    state = np.zeros(num_fruits, dtype=int)
    assert result.trace is not None
    for at in result.trace.attempts:
        if at.start_s <= t < at.grasp_end_s:
            state[at.fruit_id] = 2
        elif t >= at.grasp_end_s and at.success:
            state[at.fruit_id] = 1
    return state


def _legend_handles() -> list[Any]:
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], color="grey", linewidth=2, alpha=0.6, label="beam"),
        Line2D([], [], marker="o", linestyle="", markersize=9, markerfacecolor="none", markeredgecolor="black",
               label="gripper, retracted"),
        Line2D([], [], marker="o", linestyle="", markersize=9, color="black", label="gripper, extended"),
        Line2D([], [], marker="o", linestyle="", markersize=5, color="black", label="fruit on the tree"),
        Line2D([], [], marker="o", linestyle="", markersize=6, color="orange", label="fruit being picked"),
    ]


def _draw_frame(ax: Any, robot: Robot, scene: Scene, result: SimResult, t: float, ee_k: np.ndarray,
                beams_k: np.ndarray, bounds: np.ndarray) -> None:
    """One frame: beams (labelled by group), fruits, end effectors (labelled by arm), legend."""
    b = bounds
    ax.clear()
    ax.set_xlim(b[0, 0] - 0.1, b[0, 1] + 0.35)
    ax.set_ylim(b[2, 0] - 0.1, b[2, 1] + 0.1)
    ax.set_xlabel("x along the row (m)")
    ax.set_ylabel("z height (m)")
    ax.set_title(f"t = {t:5.1f} s of {result.makespan_s:.1f} s")
    for g, grp in enumerate(robot.groups):
        ax.plot([b[0, 0], b[0, 1]], [beams_k[g]] * 2, color="grey", linewidth=2, alpha=0.6)
        ax.text(b[0, 1] + 0.03, beams_k[g], f"beam {grp.name}", va="center", fontsize=7, color="dimgrey")
    st = _fruit_states(result, scene.num_fruits, t)
    for code, size, colour in ((0, 18, "black"), (2, 30, "orange")):
        sel = st == code
        ax.scatter(scene.positions_m[sel, 0], scene.positions_m[sel, 2], s=size, color=colour)
    for a, arm in enumerate(robot.arms):
        extended = ee_k[a, 1] > 1e-6
        ax.scatter([ee_k[a, 0]], [ee_k[a, 2]], s=120, edgecolor=arm_colour(a), linewidth=2,
                   facecolor=arm_colour(a) if extended else "none", zorder=3)
        ax.annotate(arm.name, (ee_k[a, 0], ee_k[a, 2]), xytext=(0, 9), textcoords="offset points", ha="center",
                    fontsize=7, color=arm_colour(a), zorder=4)
    ax.legend(handles=_legend_handles(), loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=7,
              frameon=False)


def render_gif(result: SimResult, robot: Robot, scene: Scene, path: str | Path, *, fps: int = 10,
               speedup: float = 10.0, max_frames: int = 600,
               progress: Callable[[int, int], None] | None = None) -> int:
    """Write an animated GIF of ``result`` (needs its trace); returns the number of frames.

    Each frame shows the beams (grey lines at their heights, labelled by group), each end
    effector (a circle in its arm's colour, labelled with the arm's name, filled while
    extended), and the fruits: black on the tree, orange while attempted, gone once picked; a
    legend under the axes says so. ``speedup`` simulated seconds pass per second of animation.
    ``progress(done, total)`` is called after every frame.
    """
    import matplotlib.pyplot as plt
    from PIL import Image

    tr = result.trace
    if tr is None:
        raise ValueError("render_gif needs a result with a recorded trace")
    n_frames = int(min(max_frames, max(2, np.ceil(result.makespan_s / speedup * fps) + 1)))
    times = np.linspace(0.0, result.makespan_s, n_frames)
    ee = np.stack([tr.ee_position(a, times) for a in range(robot.num_arms)])  # [A, k, 3]
    beams = np.stack([tr.axis_position("z", g, times) for g in range(robot.num_groups)])  # [G, k]
    bounds = robot.workspace_bounds()
    frames = []
    fig, ax = plt.subplots(figsize=(5.5, 7), dpi=72)
    fig.subplots_adjust(bottom=0.2)
    for k, t in enumerate(times):
        _draw_frame(ax, robot, scene, result, float(t), ee[:, k], beams[:, k], bounds)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        buf.seek(0)
        frames.append(Image.open(buf).convert("P", palette=Image.Palette.ADAPTIVE))
        if progress is not None:
            progress(k + 1, n_frames)
    plt.close(fig)
    out = io.BytesIO()
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    atomic_write_bytes(Path(path), out.getvalue())
    return len(frames)
