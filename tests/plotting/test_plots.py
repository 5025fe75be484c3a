"""Plots: what each chart must show a person (Agg backend, no screen)."""

from __future__ import annotations

import csv

import matplotlib
import numpy as np
from matplotlib.colors import to_rgba

import harvestplan as hp
from harvestplan.plotting.gantt import plot_gantt
from harvestplan.plotting.paths import plot_paths
from harvestplan.plotting.style import STAGE_COLOURS

matplotlib.use("Agg")


def _with_avoidance(paper, scene25):
    sol = hp.solve(paper, scene25, planner="greedy", seed=0)
    assert any(s.kind == "avoid" for s in sol.result.trace.segments)
    return sol


def test_gantt_avoidance_on_the_arms_own_row_and_beams_labelled(paper, scene25):
    """Every avoidance strip lies inside its own arm's row; beams and the makespan are labelled."""
    import matplotlib.pyplot as plt

    sol = _with_avoidance(paper, scene25)
    fig = plot_gantt(sol.result, paper)
    ax = fig.axes[0]
    pink = to_rgba(STAGE_COLOURS["avoid"])
    strips = [c for c in ax.collections if len(c.get_facecolors()) and np.allclose(c.get_facecolors()[0], pink)]
    avoid = [s for s in sol.result.trace.segments if s.kind == "avoid"]
    assert len(strips) == len(avoid)
    for coll, seg in zip(strips, avoid):
        ys = coll.get_paths()[0].vertices[:, 1]
        row = paper.num_arms - 1 - seg.arm_id
        assert row - 0.5 < ys.min() and ys.max() < row + 0.5
    texts = [t.get_text() for t in ax.texts]
    assert {f"beam {g.name}" for g in paper.groups} <= set(texts)
    assert any("makespan" in t and f"{sol.makespan_s:.1f}" in t for t in texts)
    plt.close(fig)


def test_paths_show_starts_and_visit_order(paper, scene25):
    """One start square per arm and one order number per attempt."""
    import matplotlib.pyplot as plt

    sol = _with_avoidance(paper, scene25)
    fig = plot_paths(sol.result, paper, scene25)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.texts if t.get_text().rstrip("r").isdigit()]
    assert len(labels) == sol.result.attempts
    for a in range(paper.num_arms):
        n = sum(1 for at in sol.result.trace.attempts if at.arm_id == a)
        assert n == 0 or str(n) in labels
    squares = [c for c in ax.collections if c.get_paths() and len(c.get_offsets()) == 1
               and np.allclose(c.get_facecolors()[0], to_rgba("white"))]
    assert len(squares) == paper.num_arms
    plt.close(fig)


def _fake_run(run):
    (run / "tb" / "MaskablePPO_1").mkdir(parents=True)
    with (run / "eval.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "eval_static_makespan_s", "eval_dynamic_makespan_s", "eval_dynamic_remaining"])
        for i in range(5):
            w.writerow([i * 100, 130 - i, 150 - i, 3 - i // 2])
    with (run / "tb" / "MaskablePPO_1" / "progress.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time/total_timesteps", "charts/makespan_s", "train/value_loss", "train/entropy_loss"])
        for i in range(10):
            w.writerow([i * 50, 160 - i, 0.01 / (i + 1), -1.8 + 0.1 * i])


def test_training_curves_one_quantity_per_axis(tmp_path, monkeypatch):
    """Losses of different scales get their own axes; no twin axes; legends sit below the data."""
    import harvestplan.plotting.gantt as gantt
    from harvestplan.learning import curves

    _fake_run(tmp_path / "run")
    captured = []
    orig = gantt.save_figure
    monkeypatch.setattr(gantt, "save_figure", lambda fig, path, dpi=120: (captured.append(fig), orig(fig, path, dpi)))
    out = curves.plot_run(tmp_path / "run", tmp_path / "curves.png")
    assert out.stat().st_size > 0
    fig = captured[0]
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(fig.axes) == 8 and {ax.get_title() for ax in visible} >= {"value loss", "entropy loss"}
    for ax in visible:
        assert len({ln.get_label() for ln in ax.get_lines()}) == len(ax.get_lines())
        legend = ax.get_legend()
        if legend is not None:
            assert legend.get_bbox_to_anchor().transformed(ax.transAxes.inverted()).y1 <= 0.0 + 1e-9


def test_report_plots_have_titles_with_scene_counts_and_error_bars(tmp_path):
    """beyond-the-paper plots: a title naming the scenes per point, and error bars."""
    from harvestplan.experiments import beyond
    from harvestplan.experiments.report import Report

    recs = [{"job": {"num_fruits": n, "planner": p, "setting": "static", "robot": "paper", "layout_seed": s},
             "metrics": {"makespan_s": 100.0 + n + s + (p == "b") * 5, "remaining": 0, "planning_time_s": 0.1}}
            for n in (25, 50) for p in ("a", "b") for s in range(3)]
    rep = Report(tmp_path)
    captured = []
    rep.figure = lambda name, fig, caption: captured.append(fig)  # type: ignore[method-assign]
    beyond.scale(rep, recs)
    ax = captured[0].axes[0]
    assert "3 scenes per point" in ax.get_title()
    assert len(ax.containers) == 2  # one errorbar container per planner
