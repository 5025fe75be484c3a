"""Plots of row sweeps (rows/plot.py): the design labels of the throughput plot."""

from __future__ import annotations

import numpy as np

from harvestplan.rows.plot import LABEL_GAP, plot_throughput_vs_arms, stack_above


def test_labels_stack_above_their_points_in_order_and_apart():
    """Labels sit above the highest point, one gap apart, the lowest point's label lowest."""
    ys = [0.31, 0.30, 0.33, 0.305]
    out = stack_above(ys, 0.02, 0.03)
    assert np.all(np.diff(np.sort(out)) >= 0.02 - 1e-12) and out.min() >= max(ys) + 0.03 - 1e-12
    assert list(np.argsort(out)) == list(np.argsort(ys, kind="stable"))


def test_throughput_plot_labels_of_one_arm_count_do_not_overlap(tmp_path):
    """At 8 arms with six near-equal series, the drawn design labels are at least a gap of the y axis apart."""
    recs = [{"design": d, "num_arms": a, "fruit_per_s": 0.3 + 0.001 * i + 0.01 * a, "density_per_m": dens, "mode": mode,
             "planner": "greedy"} for i, (dens, mode) in enumerate((d, m) for d in (30.0, 60.0, 100.0)
                                                                 for m in ("stop-and-go", "continuous"))
            for d, a in (("2x2", 4), ("4x2", 8), ("3x4", 12))]
    fig = plot_throughput_vs_arms(recs, tmp_path / "t.png")
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    at8 = sorted(t.xyann[1] for t in ax.texts if t.xyann[0] == 8)
    assert len(at8) == 6 and np.all(np.diff(at8) >= LABEL_GAP * (hi - lo) - 1e-9)
    assert (tmp_path / "t.png").stat().st_size > 0
