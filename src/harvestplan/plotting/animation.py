"""An animated GIF of the arms working through a plan (front view, x along the row, z height)."""

from __future__ import annotations

import io
from pathlib import Path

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


def render_gif(result: SimResult, robot: Robot, scene: Scene, path: str | Path, *, fps: int = 10,
               speedup: float = 10.0, max_frames: int = 600) -> int:
    """Write an animated GIF of ``result`` (needs its trace); returns the number of frames.

    Each frame shows the beams (grey lines at their heights), each end effector (a circle,
    filled while extended), and the fruits: black on the tree, coloured while attempted,
    gone once picked. ``speedup`` simulated seconds pass per second of animation.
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
    b = robot.workspace_bounds()
    frames = []
    fig, ax = plt.subplots(figsize=(5, 6), dpi=72)
    for k, t in enumerate(times):
        ax.clear()
        ax.set_xlim(b[0, 0] - 0.1, b[0, 1] + 0.1)
        ax.set_ylim(b[2, 0] - 0.1, b[2, 1] + 0.1)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_title(f"t = {t:5.1f} s")
        for g in range(robot.num_groups):
            ax.plot([b[0, 0], b[0, 1]], [beams[g, k]] * 2, color="grey", linewidth=2, alpha=0.6)
        st = _fruit_states(result, scene.num_fruits, t)
        on = st == 0
        ax.scatter(scene.positions_m[on, 0], scene.positions_m[on, 2], s=18, color="black")
        busy = st == 2
        ax.scatter(scene.positions_m[busy, 0], scene.positions_m[busy, 2], s=30, color="orange")
        for a in range(robot.num_arms):
            extended = ee[a, k, 1] > 1e-6
            ax.scatter([ee[a, k, 0]], [ee[a, k, 2]], s=120, edgecolor=arm_colour(a), linewidth=2,
                       facecolor=arm_colour(a) if extended else "none", zorder=3)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        buf.seek(0)
        frames.append(Image.open(buf).convert("P", palette=Image.ADAPTIVE))
    plt.close(fig)
    out = io.BytesIO()
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    atomic_write_bytes(Path(path), out.getvalue())
    return len(frames)
