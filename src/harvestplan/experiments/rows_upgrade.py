"""Chooser 4 on a sweep chooser 3 ran: run only the clocked family, read chooser 3's candidates from the cache.

Chooser 4 (rows/profiles.py) is chooser 3 plus the *clocked* family (rows/clocked_replay.py); chooser 3's
families (pace, dwell, release) are the same code, and their runs are the same runs number for
number (tests/experiments/test_rows_upgrade.py compares an upgraded record with a full chooser-4
job). So for a profile job whose chooser-3 record is in a sweep's cache, :func:`upgrade_record`
runs stop-and-go's rule and plan on the model and the clocked rounds, lets chooser 3's candidates
compete with them (``choose_profile(..., prior=...)``), and writes the chooser-4 record: the
clocked run where a clocked candidate is chosen, else chooser 3's run, unchanged. Records carry
``upgraded_from: 3``; :func:`main` appends them to the cache (resumable: a job with a chooser-4
record is skipped) and logs its progress.

    python -m harvestplan.experiments.rows_upgrade docs/results/rows/main
"""

from __future__ import annotations

import json
import logging
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from harvestplan.experiments.jobs import _append, _read_cache
from harvestplan.experiments.rows import PROFILE_CHOOSER, RowJob, job_robot, job_row, profile_outcome

log = logging.getLogger(__name__)
FROM_CHOOSER = PROFILE_CHOOSER - 1


def upgrade_record(rec: dict[str, Any]) -> dict[str, Any]:
    """The chooser-4 record of a chooser-3 profile job's record ``rec`` (see the module docstring)."""
    from harvestplan.planners.registry import get_planner
    from harvestplan.rows.profiles import choose_profile
    from harvestplan.rows.tuning import SpeedCandidate

    job = replace(RowJob(**rec["job"]), profile_chooser=PROFILE_CHOOSER)
    t0 = time.perf_counter()
    robot, row, planner = job_robot(job), job_row(job), get_planner(job.planner)
    prior = [SpeedCandidate(c["speed_mps"], c["fruit_per_s"], c["share_of_reachable"], -1.0, c["scale"], c["family"],
                            c["crawl_fraction"]) for c in rec["candidates"]]
    pt = choose_profile(robot, row.public(), planner, target_share=job.target_share, seed=job.planner_seed,
                        families=("clocked",), prior=prior)
    cands = [{"speed_mps": c.speed_mps, "fruit_per_s": c.fruit_per_s, "share_of_reachable": c.share_of_reachable,
              "scale": c.scale, "family": c.family, "crawl_fraction": c.crawl_fraction} for c in pt.candidates]
    out = {**rec, "job": asdict(job), "key": job.key, "upgraded_from": FROM_CHOOSER, "wall_s_prior": rec.get("wall_s")}
    if pt.result is None:  # chooser 3's choice stands: its run, its rule
        out["candidates"] = rec["candidates"] + cands[len(prior):]
    else:
        result, rule, cands = profile_outcome(robot, row, planner, pt, job.planner_seed)
        out.update(metrics=result.to_dict(with_stops=False), rule=rule, candidates=cands)
    out["wall_s"] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    """Upgrade every chooser-3 profile record of ``OUT/jobs.jsonl`` that has no chooser-4 record yet."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m harvestplan.experiments.rows_upgrade SWEEP_DIR", file=sys.stderr)
        return 2
    cache = Path(args[0]) / "jobs.jsonl"
    if not cache.exists():
        print(f"error: no sweep cache at {cache}; run harvestplan sweep first", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    recs = _read_cache(cache)
    todo = [r for r in recs.values() if r["job"].get("profile_chooser") == FROM_CHOOSER and "metrics" in r
            and replace(RowJob(**r["job"]), profile_chooser=PROFILE_CHOOSER).key not in recs]
    for i, rec in enumerate(todo):
        new = upgrade_record(rec)
        _append(cache, new)
        m3, m4 = rec["metrics"], new["metrics"]
        log.info("%d/%d %s: chooser %d %s %.4f at %.4f -> chooser %d %s %.4f at %.4f (%.0f s)", i + 1, len(todo),
                 json.dumps({k: rec["job"][k] for k in ("design", "fruits_per_m", "layout_seed")}), FROM_CHOOSER,
                 rec["rule"]["family"], m3["fruit_per_s"], m3["share_of_reachable"], PROFILE_CHOOSER, new["rule"]["family"],
                 m4["fruit_per_s"], m4["share_of_reachable"], new["wall_s"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
