"""The speed-profile chooser (rows/profiles.py) on a tuning row: every candidate, its CPU time, and stop-and-go.

    python benchmarks/bench_profile_chooser.py 4x2 100 --layout 5

Tuning layouts are those the committed sweeps do not use (they use layouts 0 and 1). Prints
the share floor (stop-and-go's share on the model), the chosen profile, stop-and-go as the
sweep runs it, their ratio, and per candidate its family, creep, scale, fruit/s, share and mean speed; then the CPU seconds
of each continuous run (``time.process_time``: one core's cost, whatever the load).
"""

from __future__ import annotations

import argparse
import time

import harvestplan.rows.continuous as rc
from harvestplan.experiments.rows import RowJob, job_robot, job_row
from harvestplan.planners.registry import get_planner
from harvestplan.rows.profiles import choose_profile
from harvestplan.rows.tuning import choose_rule
from harvestplan.rows.windows import run_stop_and_go


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("design")
    ap.add_argument("density", type=float)
    ap.add_argument("--layout", type=int, default=5)
    ap.add_argument("--length-m", type=float, default=20.0)
    a = ap.parse_args()
    cpu: list[float] = []
    run = rc.run_continuous

    def timed(*args, **kw):  # noqa: ANN002, ANN003, ANN202
        t = time.process_time()
        out = run(*args, **kw)
        cpu.append(time.process_time() - t)
        return out

    rc.run_continuous = timed  # choose_profile imports it from the module at call time
    job = RowJob(a.design, a.density, a.length_m, a.layout)
    robot, row = job_robot(job), job_row(job)
    planner = get_planner("greedy")
    run_stop_and_go(robot, job_row(RowJob(a.design, a.density, 2.0, a.layout)), planner)  # compile the kernels
    t = time.process_time()
    pt = choose_profile(robot, row.public(), planner)
    total = time.process_time() - t
    sg = run_stop_and_go(robot, row, planner, choose_rule(robot, row.public(), planner).rule)
    print(f"{a.design} {a.density:g}/m layout {a.layout}, {row.num_fruits} fruits: floor {pt.floor_share:.4f}; chosen "
          f"{pt.family} creep {pt.crawl_fraction:g} scale {pt.scale:.3f}: {pt.result.fruit_per_s:.4f} fruit/s at "
          f"{pt.result.share_of_reachable:.4f}; chooser CPU {total:.1f} s ({len(cpu)} continuous runs, {sum(cpu):.1f} s)")
    print(f"stop-and-go {sg.fruit_per_s:.4f} at {sg.share_of_reachable:.4f}; ratio {pt.result.fruit_per_s / sg.fruit_per_s:.3f}")
    for c in pt.candidates:
        print(f"  {c.family:5s} creep {c.crawl_fraction:4.1f} scale {c.scale:.3f}: {c.fruit_per_s:.4f} at "
              f"{c.share_of_reachable:.4f}, mean {1000 * c.speed_mps:.2f} mm/s")
    print("CPU s per continuous run, in the order run:", " ".join(f"{s:.1f}" for s in cpu))


if __name__ == "__main__":
    main()
