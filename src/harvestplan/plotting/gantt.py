"""Gantt chart of every arm's stages and waits (approach, extend, grasp, retract, place)."""

from __future__ import annotations

from pathlib import Path

from harvestplan.plotting.style import STAGE_COLOURS
from harvestplan.robot.description import Robot
from harvestplan.sim.metrics import SimResult


def plot_gantt(result: SimResult, robot: Robot, path: str | Path | None = None, title: str = ""):  # noqa: ANN201
    """Draw one row per arm (top group first); waits hatched, avoidance moves thin.

    Args:
        result: A run with a recorded trace.
        robot: The robot it ran on (arm names).
        path: Where to save the PNG (atomically); None to only return the figure.
        title: Figure title.

    Returns:
        The matplotlib Figure.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    if result.trace is None:
        raise ValueError("plot_gantt needs a result with a recorded trace")
    arms = robot.arms
    fig, ax = plt.subplots(figsize=(12, 0.6 * len(arms) + 1.6))
    for seg in result.trace.segments:
        row = len(arms) - 1 - seg.arm_id
        if seg.kind == "avoid":
            ax.broken_barh([(seg.start_s, seg.duration_s)], (row - 0.42, 0.14), color=STAGE_COLOURS["avoid"])
            continue
        hatch = "///" if seg.kind == "wait" else None
        ax.broken_barh([(seg.start_s, seg.duration_s)], (row - 0.3, 0.6), facecolors=STAGE_COLOURS[seg.kind],
                       edgecolor="white" if hatch is None else "#666666", linewidth=0.4, hatch=hatch)
    for at in result.trace.attempts:
        if not at.success:
            row = len(arms) - 1 - at.arm_id
            ax.plot([at.grasp_end_s], [row + 0.38], marker="v", color="black", markersize=4)
    ax.set_yticks(range(len(arms)))
    ax.set_yticklabels([a.name for a in reversed(arms)])
    ax.set_xlabel("time (s)")
    ax.set_xlim(0, max(result.makespan_s, 1e-9) * 1.01)
    ax.axvline(result.makespan_s, color="black", linestyle="--", linewidth=0.8)
    handles = [Patch(facecolor=c, label=k) for k, c in STAGE_COLOURS.items()]
    handles.append(plt.Line2D([], [], marker="v", color="black", linestyle="", label="failed attempt"))
    ax.legend(handles=handles, ncol=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), fontsize=8, frameon=False)
    ax.set_title(title or f"makespan {result.makespan_s:.1f} s, {result.picked} picked, {result.attempts} attempts")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig, path: str | Path, dpi: int = 120) -> None:  # noqa: ANN001
    """Save a figure as PNG atomically and close it."""
    import io

    import matplotlib.pyplot as plt

    from harvestplan.util.files import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
