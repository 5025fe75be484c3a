"""The learned planners' observation encoder."""

from __future__ import annotations

import numpy as np

from harvestplan.learning.features import FeatureLayout, ObservationEncoder
from harvestplan.planners.rules import NearestPlanner
from harvestplan.sim.simulator import Simulator


def test_layout_sizes(paper):
    """The flat vector is n_max tokens of F plus U global features."""
    lay = FeatureLayout.for_robot(paper, 30)
    assert lay.obs_dim == 30 * lay.fruit_feat + lay.global_feat
    assert lay.num_actions == 30 * paper.max_arms_per_group


def test_encoding_matches_mask_and_leaves_the_simulator_alone(paper, scene25):
    """Pair mask columns equal the simulator's available mask, padding rows are zero, the state is untouched."""
    enc = ObservationEncoder(paper, 30)
    sim = Simulator(paper, scene25, record_trace=False)
    rng = np.random.default_rng(0)
    planner = NearestPlanner()
    lay = enc.layout
    while not sim.done:
        before = sim.snapshot()
        tok, _ = enc.encode_parts(sim, scene25.observed_m)
        for a, b in zip(before.arrays, sim.snapshot().arrays):
            np.testing.assert_array_equal(a, b)
        mask = sim.available_mask()
        for arm in range(mask.shape[1]):
            np.testing.assert_array_equal(tok[:25, lay.pair_offset + 5 * arm] > 0.5, mask[:, arm])
        assert not tok[25:].any()
        np.testing.assert_array_equal(enc.action_mask(sim).reshape(30, -1)[:25], mask)
        sim.decide(*planner.decide(sim, scene25, rng))


def test_pair_timings_are_the_simulators(paper, scene25):
    """The grasp-end feature of a pair equals the grasp end the simulator then schedules."""
    enc = ObservationEncoder(paper, 25)
    sim = Simulator(paper, scene25, record_trace=False)
    lay = enc.layout
    tok, _ = enc.encode_parts(sim)
    f, a = map(int, np.argwhere(sim.available_mask())[3])
    t0 = sim.now_s
    out = sim.decide(f, a)
    assert abs(t0 + 10.0 * tok[f, lay.pair_offset + 5 * a + 2] - out.grasp_end_s) < 1e-9
