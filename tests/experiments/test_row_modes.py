"""Stop-and-go against continuous motion at the same share picked (experiments.rows.mode_comparison)."""

from __future__ import annotations

from dataclasses import asdict

from harvestplan.experiments.rows import RowJob, mode_comparison


def _rec(mode: str, fps: float, share: float, **extra: object) -> dict:
    job = RowJob("2x2", 30.0, 20.0, 0, mode=mode)
    return {"job": asdict(job), "key": job.key, "num_arms": 4, "metrics": {"fruit_per_s": fps, "share_of_reachable": share},
            **extra}


def test_matched_speed_is_the_fastest_reaching_stop_and_gos_share():
    """The matched continuous speed is the fastest tried whose share is at least stop-and-go's."""
    cands = [{"speed_mps": 0.004, "fruit_per_s": 0.20, "share_of_reachable": 0.99},
             {"speed_mps": 0.005, "fruit_per_s": 0.24, "share_of_reachable": 0.95},
             {"speed_mps": 0.006, "fruit_per_s": 0.27, "share_of_reachable": 0.90}]
    sg = _rec("stop-and-go", 0.25, 0.94)
    c = _rec("continuous", 0.27, 0.90, rule={"speed_mps": 0.006}, candidates=cands, model_is_row=True)
    (row,) = mode_comparison([sg, c])
    assert row["matched_speed_mps"] == 0.005 and row["matched_over_sg"] == 0.24 / 0.25
    assert row["c_fruit_per_s"] == 0.27 and row["sg_share_of_reachable"] == 0.94


def test_no_match_when_no_speed_reaches_the_share_or_the_model_is_not_the_row():
    """Nothing is matched above every tried share, nor from tuning runs that were not of the row itself."""
    cands = [{"speed_mps": 0.004, "fruit_per_s": 0.20, "share_of_reachable": 0.97}]
    sg = _rec("stop-and-go", 0.25, 0.99)
    (row,) = mode_comparison([sg, _rec("continuous", 0.2, 0.97, rule={"speed_mps": 0.004}, candidates=cands, model_is_row=True)])
    assert row["matched_speed_mps"] == "" and row["matched_over_sg"] == ""
    sg = _rec("stop-and-go", 0.25, 0.9)
    (row,) = mode_comparison([sg, _rec("continuous", 0.2, 0.97, rule={"speed_mps": 0.004}, candidates=cands, model_is_row=False)])
    assert row["matched_speed_mps"] == ""


def test_mode_curves_plot(tmp_path):
    """The per-design plot of continuous speeds and stop-and-go points is written."""
    from harvestplan.rows.plot import plot_mode_curves

    cands = [{"speed_mps": 0.004, "fruit_per_s": 0.20, "share_of_reachable": 0.99},
             {"speed_mps": 0.005, "fruit_per_s": 0.24, "share_of_reachable": 0.95}]
    sg_cands = [{"step_fraction": 1.0, "dwell_cap_s": 100.0, "fruit_per_s": 0.25, "share_of_reachable": 0.94}]
    prof = [{**c, "family": f, "crawl_fraction": k, "scale": 1.0 + i / 10} for i, c in enumerate(cands)
            for f, k in (("pace", -1.0), ("dwell", 0.0))]
    recs = [_rec("stop-and-go", 0.25, 0.94, candidates=sg_cands),
            _rec("continuous", 0.24, 0.95, rule={"speed_mps": 0.005}, candidates=cands + prof)]
    plot_mode_curves(recs, tmp_path / "modes.png")
    assert (tmp_path / "modes.png").stat().st_size > 0
