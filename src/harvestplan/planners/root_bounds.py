"""The analytic lower bounds of a relaxation, all together (docs/lower_bound.md items 9, 10, 17, 20-22).

Milliseconds to compute; ``exact`` reports them at the root, the report, ``plan --json`` and the
demo show them for every plan, and the ``cpsat`` planner uses them as the floor of its model.
"""

from __future__ import annotations

import numpy as np

from harvestplan.planners.cpsat_model import (
    Relaxation,
    analytic_bound,
    height_windows,
    jackson_window_bound,
    last_tail_s,
    setup_load_bound,
    window_heads,
)
from harvestplan.planners.window_bound import window_setup_bound

BIG_S = 1e9  # a forbidden pair in an assignment


def exclusive_chain_bound(rel: Relaxation) -> float:
    """Per group, the fruits only it reaches as a chain with distinct predecessors (docs/lower_bound.md, item 22).

    Group ``g`` must pick every fruit ``X_g`` that no other group reaches. Along ``g``'s picks each
    pick's predecessor is ``g``'s previous pick (any fruit ``g`` reaches) or ``g``'s start, and no
    two picks share one; so ``g``'s last grasp end is at least its release plus the least
    assignment of distinct predecessors to ``X_g`` with costs extend + grasp + beam gap (item 19)
    or + first-pick setup, and the makespan at least that plus :func:`last_tail_s`.
    """
    from harvestplan.planners.assignment import min_cost_assignment

    count = np.zeros(len(rel.fruits), dtype=np.int64)
    for idx in rel.groups:
        count[idx] += 1
    bound = 0.0
    for g, idx in enumerate(rel.groups):
        reach = np.asarray(idx, dtype=np.int64)
        mine = reach[count[reach] == 1]
        if len(mine) == 0:
            continue
        gap = rel.beam_gap_s[g][np.ix_(reach, mine)].T  # [successor j in mine, predecessor i in reach]
        gap = np.where(reach[None, :] == mine[:, None], np.inf, gap)
        mat = np.hstack([np.where(np.isfinite(gap), gap, BIG_S), rel.first_s[g, mine][:, None]])
        mat = mat + rel.dur_s[mine][:, None]
        rows, cols = min_cost_assignment(mat)
        value = float(mat[rows, cols].sum())
        if value < BIG_S:
            mask = np.zeros(len(rel.fruits), dtype=bool)
            mask[mine] = True
            bound = max(bound, float(rel.release_s[g]) + value + last_tail_s(rel, g, mask))
    return bound


def relaxation_bound(rel: Relaxation) -> float:
    """The largest of the analytic bounds: single fruit and load (9), Jackson per window (10),
    beam-gap setup and assignment load (17, 20), window setups (21), exclusive chains (22)."""
    bound = analytic_bound(rel)
    if len(rel.fruits) == 0:
        return float(bound)
    windows = height_windows(rel)
    return float(max(bound, jackson_window_bound(rel), setup_load_bound(rel),
                     window_setup_bound(rel, windows, window_heads(rel)), exclusive_chain_bound(rel)))
