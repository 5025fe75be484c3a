"""Continuous motion on stop-and-go's clock against stop-and-go, on rows the committed sweep does not hold (held out).

    python benchmarks/bench_rows_clocked.py                       # 7 designs x 30/60/100 fruit/m, layout 2, 20 m
    python benchmarks/bench_rows_clocked.py --layouts 3 --length-m 30 --designs 4x2,6x2

For each design and row (``harvestplan.experiments.rows.job_row``: the sweep's generator, other
layout seeds or lengths than the committed sweep's), stop-and-go chooses its rule on the model of
the row and runs the row (as a sweep job does); then only chooser 4's clocked family runs
(``choose_profile(..., families=("clocked",))``, rows/clocked_replay.py). Prints per pair stop-and-go's
fruit/s and share, the fastest clocked candidate whose share reaches stop-and-go's over
stop-and-go (chooser 4, which also tries pace, dwell and release, is at least that), the rounds
it took, and CPU seconds; then the mean, the range and how many pairs are at least 1.0.
The simulated figures do not depend on the machine's load; the CPU seconds do a little.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import platform
import time

import numpy as np

from harvestplan.experiments.rows import RowJob, job_robot, job_row
from harvestplan.planners.registry import get_planner
from harvestplan.rows.profiles import choose_profile
from harvestplan.rows.tuning import choose_rule
from harvestplan.rows.windows import run_stop_and_go

DESIGNS = "2x2,paper,4x2,2x4,6x2,3x4,4x3"


def pair(design: str, density: float, layout: int, length_m: float) -> tuple[float, float, float | None, int, float]:
    """``(sg fruit/s, sg share, clocked over sg at sg's share or None, candidates, cpu s)`` for one row."""
    t0 = time.process_time()
    job = RowJob(design, density, length_m=length_m, layout_seed=layout)
    robot, row, planner = job_robot(job), job_row(job), get_planner("greedy")
    sg = run_stop_and_go(robot, row, planner, choose_rule(robot, row.public(), planner, target_share=0.9).rule)
    pt = choose_profile(robot, row.public(), planner, target_share=0.9, families=("clocked",))
    ok = [c.fruit_per_s for c in pt.candidates if c.share_of_reachable >= sg.share_of_reachable - 1e-12]
    ratio = max(ok) / sg.fruit_per_s if ok and sg.fruit_per_s > 0 else None
    return sg.fruit_per_s, sg.share_of_reachable, ratio, len(pt.candidates), time.process_time() - t0


def main() -> None:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", default=DESIGNS)
    ap.add_argument("--densities", default="30,60,100")
    ap.add_argument("--layouts", default="2", help="layout seeds (the committed sweep has 0 and 1)")
    ap.add_argument("--length-m", type=float, default=20.0)
    a = ap.parse_args()
    print(f"# {_dt.date.today()} {platform.node()} {platform.processor() or platform.machine()}; held-out rows, "
          f"{a.length_m:g} m, layouts {a.layouts}")
    ratios = []
    for d in a.designs.split(","):
        for dens in (float(x) for x in a.densities.split(",")):
            for lay in (int(x) for x in a.layouts.split(",")):
                fps, share, ratio, n, cpu = pair(d, dens, lay, a.length_m)
                shown = "none reaches it" if ratio is None else f"{ratio:.4f}"
                print(f"{d:6s} {dens:5g}/m layout {lay}: stop-and-go {fps:.4f} fruit/s at {100 * share:.1f} %; "
                      f"clocked at that share / stop-and-go {shown} ({n} candidates, {cpu:.1f} s CPU)", flush=True)
                ratios.append(np.nan if ratio is None else ratio)
    r = np.array(ratios)
    ok = r[np.isfinite(r)]
    print(f"{r.size} pairs: mean {ok.mean():.4f}, {ok.min():.4f}-{ok.max():.4f}, {int((ok >= 1.0).sum())} of {r.size} at least "
          f"1.0, {int((~np.isfinite(r)).sum())} with no clocked candidate at stop-and-go's share")


if __name__ == "__main__":
    main()
