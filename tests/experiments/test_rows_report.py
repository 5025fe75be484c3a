"""The per-pair table of a row sweep, written from its cache (experiments.rows_report)."""

from __future__ import annotations

import json
from dataclasses import asdict

import pytest

from harvestplan.errors import HarvestPlanError
from harvestplan.experiments.rows import PROFILE_CHOOSER, RowJob
from harvestplan.experiments.rows_report import BEGIN, END, main, pairs_markdown, write_between_markers


def _rec(mode: str, fps: float, share: float, chooser: int = 1, **extra: object) -> dict:
    plan = {"speed_plan": "profile", "profile_chooser": chooser} if mode == "continuous" else {}
    job = RowJob("2x2", 30.0, 20.0, 0, mode=mode, **plan)
    return {"job": asdict(job), "key": job.key, "num_arms": 4, "metrics": {"fruit_per_s": fps, "share_of_reachable": share},
            "model_is_row": True, **extra}


def _records() -> list[dict]:
    rule = {"speed_mps": 0.005, "profile_min_mps": 1e-6, "profile_max_mps": 0.2, "family": "dwell", "crawl_fraction": 0.0,
            "scale": 1.02, "floor_share": 0.94, "slow_time_share": 0.97,
            "profile": {"start_s": [0.0, 10.0, 20.0], "speeds_mps": [0.2375, 1e-5, 0.2375]}}
    new = _rec("continuous", 0.26, 0.95, PROFILE_CHOOSER, rule=rule,
               candidates=[{"speed_mps": 0.005, "fruit_per_s": 0.26, "share_of_reachable": 0.95},
                           {"speed_mps": 0.004, "fruit_per_s": 0.255, "share_of_reachable": 0.93, "family": "clocked", "scale": 1.0,
                            "crawl_fraction": 0.0}])
    old = _rec("continuous", 0.27, 0.90, PROFILE_CHOOSER - 1, rule={"speed_mps": 0.006},
               candidates=[{"speed_mps": 0.004, "fruit_per_s": 0.24, "share_of_reachable": 0.95}])
    new["metrics"]["total_time_s"] = 30.0
    return [_rec("stop-and-go", 0.25, 0.94, rule={"step_fraction": 1.0, "dwell_cap_s": 120.0}), new, old]


def test_pairs_table_reads_the_planned_run_and_the_previous_chooser():
    """Each pair shows the planned profile's run over stop-and-go, the previous chooser's match and clocked at scale 1."""
    text = pairs_markdown(_records())
    line = [x for x in text.splitlines() if x.startswith("| 2x2")][0]
    assert "dwell, creep 0 step, scale 1.020" in line and line.endswith("| 1.040 | 1.040 | **0.960** | 93.0 %, 1.020 |")
    assert "| 100 %, 66.7 % |" in line  # the dashes: all the travel in two thirds of the time
    assert "1 pairs (1 with chooser" in text and "mean 1.040" in text and "1 of 1 at least 1.0" in text


def test_pairs_not_rerun_fall_back_to_the_previous_chooser_marked():
    """A pair without today's chooser's run shows the previous chooser's, marked, and the summary counts it."""
    recs = _records()
    recs[2]["rule"] = {**recs[1]["rule"], "family": "pace", "crawl_fraction": -1.0, "scale": 1.2}
    recs[2]["metrics"]["total_time_s"] = 30.0
    text = pairs_markdown([recs[0], recs[2]])
    line = [x for x in text.splitlines() if x.startswith("| 2x2")][0]
    assert f"pace, scale 1.200 (chooser {PROFILE_CHOOSER - 1}: not rerun)" in line and "(0 with chooser" in text


def test_table_is_written_between_the_markers(tmp_path):
    """The command writes the table between the page's markers and refuses a page without them."""
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "jobs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in _records()))
    doc = tmp_path / "rows.md"
    doc.write_text(f"before\n{BEGIN}\nold table\n{END}\nafter\n")
    text = main([str(out), "--write", str(doc)])
    assert doc.read_text() == f"before\n{BEGIN}\n{text}\n{END}\nafter\n"
    (tmp_path / "bare.md").write_text("no markers\n")
    with pytest.raises(HarvestPlanError, match="markers"):
        write_between_markers(tmp_path / "bare.md", text)


def test_main_table_lists_every_stop_and_go_job_with_its_continuous_runs():
    """The main table has one line per stop-and-go job, the planned profile's run and the previous chooser's beside it."""
    from harvestplan.experiments.rows_report import main_markdown

    recs = _records()
    for r in recs:
        r["metrics"].update(share_picked=r["metrics"]["share_of_reachable"], arm_utilisation=0.5)
        r["job"].update(v_x_mps=0.25, v_y_mps=0.1)
    (line,) = [x for x in main_markdown(recs).splitlines() if x.startswith("| 2x2")]
    assert line.startswith("| 2x2 | 4 | 30 | 0 | 0.250 | 94.0 % (94.0 %) | 50 % | 0.260 | 95.0 % (95.0 %) | 50 % | 5.00 |")
    assert line.endswith("| 0.270, 90.0 % | - |")
    (line,) = [x for x in main_markdown(recs[:1] + recs[2:]).splitlines() if x.startswith("| 2x2")]
    assert f"| 0.270 (chooser {PROFILE_CHOOSER - 1}) | 90.0 % (90.0 %) |" in line  # not rerun yet: the previous chooser's run, marked
    (line,) = [x for x in main_markdown(recs[:1]).splitlines() if x.startswith("| 2x2")]
    assert "not run" in line
