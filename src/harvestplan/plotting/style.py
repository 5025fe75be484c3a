"""Shared plot settings: the Agg backend (no screen needed) and one colour per stage and arm."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

STAGE_COLOURS = {
    "approach": "#4e79a7",
    "extend": "#59a14f",
    "grasp": "#e15759",
    "retract": "#edc948",
    "place": "#b07aa1",
    "wait": "#bab0ac",
    "avoid": "#ff9da7",
}


def arm_colour(arm_id: int) -> tuple[float, float, float, float]:
    """A distinct colour per arm (tab10 cycle)."""
    import matplotlib.pyplot as plt

    return plt.get_cmap("tab10")(arm_id % 10)
