"""Gantt chart of every arm's stages and waits (approach, extend, grasp, retract, place)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from harvestplan.plotting.style import STAGE_COLOURS
from harvestplan.robot.description import Robot
from harvestplan.sim.metrics import SimResult

_BAR = 0.3  # half-height of a stage bar, in row units
_AVOID = 0.12  # height of the avoidance strip at the bottom of the arm's own row


def _row_of(robot: Robot, arm_id: int) -> int:
    """Rows from the top: Arm-1 (top group, left arm) is the top row."""
    return robot.num_arms - 1 - arm_id


def _draw_segments(ax: Any, result: SimResult, robot: Robot) -> None:
    assert result.trace is not None
    for seg in result.trace.segments:
        row = _row_of(robot, seg.arm_id)
        if seg.kind == "avoid":  # a strip inside the arm's own bar band, drawn over any stage
            ax.broken_barh([(seg.start_s, seg.duration_s)], (row - _BAR, _AVOID), facecolors=STAGE_COLOURS["avoid"],
                           edgecolor="#b0303f", linewidth=0.5, zorder=3)
            continue
        hatch = "///" if seg.kind == "wait" else None
        ax.broken_barh([(seg.start_s, seg.duration_s)], (row - _BAR, 2 * _BAR), facecolors=STAGE_COLOURS[seg.kind],
                       edgecolor="white" if hatch is None else "#666666", linewidth=0.4, hatch=hatch, zorder=2)
    for at in result.trace.attempts:
        if not at.success:
            ax.plot([at.grasp_end_s], [_row_of(robot, at.arm_id) + _BAR + 0.08], marker="v", color="black",
                    markersize=5, zorder=4)


def _label_beams(ax: Any, robot: Robot) -> None:
    """Shade each beam's rows alternately, separate them, and name the beam at the right edge."""
    from matplotlib.transforms import blended_transform_factory

    tf = blended_transform_factory(ax.transAxes, ax.transData)
    for g, grp in enumerate(robot.groups):
        lo = int(robot.group_arm_offsets[g])
        rows = [_row_of(robot, a) for a in range(lo, lo + len(grp.arms))]
        top, bottom = max(rows) + 0.5, min(rows) - 0.5
        if g % 2 == 0:
            ax.axhspan(bottom, top, color="#f2f2f2", zorder=0)
        if g > 0:
            ax.axhline(top, color="#999999", linewidth=0.8, zorder=1)
        ax.text(1.005, 0.5 * (top + bottom), f"beam {grp.name}", transform=tf, rotation=90, va="center",
                ha="left", fontsize=9, color="#444444")


def plot_gantt(result: SimResult, robot: Robot, path: str | Path | None = None, title: str = "") -> Any:
    """Draw one row per arm (top group first), grouped and labelled by beam.

    Stages are bars; waits are hatched; an avoidance move (the arm pushed aside by a sibling
    or another beam) is a pink strip along the bottom of that arm's own row; a failed attempt
    is a triangle above the row; a dashed line marks the makespan.

    Args:
        result: A run with a recorded trace.
        robot: The robot it ran on (arm and beam names).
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
    fig, ax = plt.subplots(figsize=(12, 0.62 * len(arms) + 1.8))
    _label_beams(ax, robot)
    _draw_segments(ax, result, robot)
    ax.set_yticks(range(len(arms)))
    ax.set_yticklabels([a.name for a in reversed(arms)])
    ax.set_ylim(-0.5, len(arms) - 0.5)
    ax.set_xlabel("time (s)")
    makespan = max(result.makespan_s, 1e-9)
    ax.set_xlim(0, makespan * 1.06)
    ax.axvline(makespan, color="black", linestyle="--", linewidth=0.9, zorder=5)
    ax.text(makespan, len(arms) - 0.5, f" makespan\n {result.makespan_s:.1f} s", va="top", ha="left", fontsize=8)
    handles: list[Any] = [Patch(facecolor=c, label=k) for k, c in STAGE_COLOURS.items() if k not in ("wait", "avoid")]
    handles.append(Patch(facecolor=STAGE_COLOURS["wait"], edgecolor="#666666", hatch="///", label="wait"))
    handles.append(Patch(facecolor=STAGE_COLOURS["avoid"], edgecolor="#b0303f", label="avoidance move (own row)"))
    handles.append(plt.Line2D([], [], marker="v", color="black", linestyle="", label="failed attempt"))
    ax.legend(handles=handles, ncol=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=8, frameon=False)
    ax.set_title(title or f"makespan {result.makespan_s:.1f} s, {result.picked} picked, {result.attempts} attempts")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> None:
    """Save a figure as PNG atomically and close it."""
    import io

    import matplotlib.pyplot as plt

    from harvestplan.util.files import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
