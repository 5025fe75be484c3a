"""Chooser 4 from a chooser-3 record: only the clocked family runs (experiments.rows_upgrade)."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import pytest

from harvestplan.experiments.rows import PROFILE_CHOOSER, RowJob, job_robot, job_row, profile_outcome, run_row_job
from harvestplan.experiments.rows_upgrade import main, upgrade_record
from harvestplan.planners.registry import get_planner
from harvestplan.rows.profiles import choose_profile


def _chooser3_record(job: RowJob) -> dict:
    """What a chooser-3 sweep job recorded: pace, dwell and release (the same code as chooser 4's families)."""
    old = replace(job, profile_chooser=PROFILE_CHOOSER - 1)
    robot, row, planner = job_robot(old), job_row(old), get_planner(old.planner)
    pt = choose_profile(robot, row.public(), planner, target_share=old.target_share, families=("pace", "dwell", "release"))
    result, rule, cands = profile_outcome(robot, row, planner, pt, 0)
    return {"job": asdict(old), "key": old.key, "num_arms": robot.num_arms, "num_groups": robot.num_groups,
            "num_fruits": row.num_fruits, "skipped": "", "metrics": result.to_dict(with_stops=False), "model_is_row": True,
            "rule": rule, "candidates": cands, "wall_s": 1.0}


@pytest.mark.parametrize(("density", "length_m", "family"), [(30.0, 3.0, "clocked"), (15.0, 4.0, "pace")])
def test_upgraded_record_is_the_full_chooser_4_job(tmp_path, density, length_m, family):
    """Upgrading a chooser-3 record gives the record a chooser-4 job writes itself (run, rule, candidates), whether a
    clocked candidate or chooser 3's is chosen, and the command appends it to the cache once."""
    job = RowJob("4x2", density, length_m=length_m, mode="continuous", speed_plan="profile", profile_chooser=PROFILE_CHOOSER)
    full = run_row_job(job)
    rec3 = _chooser3_record(job)
    new = upgrade_record(rec3)
    assert new["key"] == job.key and new["upgraded_from"] == PROFILE_CHOOSER - 1
    timed = ("planning_time_s",)  # the planners' calculation time, measured: not a simulated figure
    assert {k: v for k, v in new["metrics"].items() if k not in timed} == {k: v for k, v in full["metrics"].items()
                                                                          if k not in timed}
    assert new["rule"] == full["rule"] and new["rule"]["family"] == family
    key = ("family", "scale", "fruit_per_s", "share_of_reachable")
    assert sorted(tuple(c[k] for k in key) for c in new["candidates"]) == sorted(tuple(c[k] for k in key)
                                                                                for c in full["candidates"])
    cache = tmp_path / "jobs.jsonl"
    cache.write_text(json.dumps(rec3) + "\n")
    assert main([str(tmp_path)]) == 0 and main([str(tmp_path)]) == 0
    assert [json.loads(x)["job"]["profile_chooser"] for x in cache.read_text().splitlines()] == [PROFILE_CHOOSER - 1,
                                                                                              PROFILE_CHOOSER]


def test_upgrade_refuses_a_missing_cache(tmp_path, capsys):
    """A folder without a sweep cache is a one-line error and exit status 2."""
    assert main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("error: no sweep cache")
