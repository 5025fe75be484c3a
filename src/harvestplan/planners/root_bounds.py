"""The analytic lower bounds of a relaxation, all together (docs/lower_bound.md items 9, 10, 17, 20, 21).

Milliseconds to compute; ``exact`` reports them at the root, the report, ``plan --json`` and the
demo show them for every plan, and the ``cpsat`` planner uses them as the floor of its model.
"""

from __future__ import annotations

from harvestplan.planners.cpsat_model import (
    Relaxation,
    analytic_bound,
    height_windows,
    jackson_window_bound,
    setup_load_bound,
    window_heads,
)
from harvestplan.planners.window_bound import window_setup_bound


def relaxation_bound(rel: Relaxation) -> float:
    """The largest of the analytic bounds: single fruit and load (9), Jackson per window (10),
    beam-gap setup and assignment load (17, 20), window setups (21)."""
    bound = analytic_bound(rel)
    if len(rel.fruits) == 0:
        return float(bound)
    windows = height_windows(rel)
    return float(max(bound, jackson_window_bound(rel), setup_load_bound(rel),
                     window_setup_bound(rel, windows, window_heads(rel))))
