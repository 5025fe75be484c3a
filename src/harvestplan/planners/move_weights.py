"""The move kinds' weights of the local search (:mod:`harvestplan.planners.lns`): priors per scene, adaptation.

Each batch of moves draws a kind with probability proportional to its weight
(:func:`harvestplan.planners.lns_moves.draw`). A kind's weight is its prior on the scene
(:func:`scene_prior`: :attr:`LNSParams.move_weights`, the time-aligned moves scaled by the share
of shared fruits) times an adaptive factor (:func:`adapt`, ALNS): its recent makespan gain per
evaluation, with a floor. Nothing here reads the clock, so the weights, hence the search, are
the same on any machine under an iteration or evaluation stop.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.lns_moves import ALIGNED_KINDS
from harvestplan.planners.state import PlanningState


class WeightParams(Protocol):
    """The fields of :class:`harvestplan.planners.lns.LNSParams` the weights read (documented there)."""

    @property
    def move_weights(self) -> tuple[float, ...]: ...  # noqa: D102 - the protocol's fields
    @property
    def aligned_min_fruits(self) -> int: ...  # noqa: D102
    @property
    def adapt_decay(self) -> float: ...  # noqa: D102
    @property
    def adapt_floor(self) -> float: ...  # noqa: D102


def scene_prior(p: WeightParams, state: PlanningState, fruits: np.ndarray, picks: int) -> np.ndarray:
    """The move kinds' prior weights on this scene: ``p.move_weights``, the time-aligned moves scaled.

    The aligned moves (:data:`harvestplan.planners.lns_moves.ALIGNED_KINDS`) get their weight
    times the share of ``fruits`` that arms of more than one group reach (the moves have nothing
    to do where one group alone reaches a fruit), and 0 on plans of fewer than
    ``p.aligned_min_fruits`` picks.
    """
    prior = np.array(p.move_weights, dtype=np.float64)
    shared = 0.0
    if picks >= p.aligned_min_fruits and len(fruits) > 0:
        groups = state.reach[fruits].astype(np.int64) @ np.eye(state.num_groups, dtype=np.int64)[state.arm_group]
        shared = float(((groups > 0).sum(axis=1) > 1).mean())
    for k in ALIGNED_KINDS:
        prior[k] *= shared
    if prior.sum() <= 0:  # only aligned moves were asked for, on a scene without them
        raise HarvestPlanError("move_weights leave no move kind for this scene (the aligned moves need "
                               f"{p.aligned_min_fruits}+ picks and shared fruits); give another kind a weight > 0")
    return prior


def adapt(p: WeightParams, score: np.ndarray, stats: np.ndarray, prior: np.ndarray | None = None) -> np.ndarray:
    """Adaptive move weights (ALNS): each kind's makespan gain per evaluation, decayed over batches.

    ``score [NUM_MOVES, 2]`` (decayed evaluations, decayed gain) is updated in place from the
    batch's ``stats`` (which is reset); a kind's weight is its prior (:func:`scene_prior`;
    None: ``p.move_weights``) times ``adapt_floor`` plus the rest in proportion to its rate over
    the best kind's. Deterministic: no clock.
    """
    score *= p.adapt_decay
    score += stats
    stats[:] = 0.0
    rate = score[:, 1] / np.maximum(score[:, 0], 1.0)
    prior = np.array(p.move_weights, dtype=np.float64) if prior is None else prior
    if rate.max() <= 0:
        return prior
    return prior * (p.adapt_floor + (1.0 - p.adapt_floor) * rate / rate.max())

