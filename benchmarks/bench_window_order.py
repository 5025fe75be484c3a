"""Why a run does not follow the height window's least path, and a start that does (issue 10, session 11).

Run:  python benchmarks/bench_window_order.py [--scenes overlap:100:3100,overlap:100:1001] [--iters 2000]
          [--path-dtime 10]

Each scene is ``family:fruits:seed`` (``make_scene(paper_robot(), fruits, default_rng(seed), family)``;
3000 + n and 1001-1003: tuning scenes). For the binding window of item 21 (docs/lower_bound.md) it
prints one row per plan, with the plan's makespan, its window picks per group (upper / lower), the
cross transitions (consecutive window picks by different groups), and its window gaps (grasp end
to the next extension start, summed) split into the **wait** before each approach and the
**approach**, against item 21's **least gaps** of the same pairs, and the part of the picking arm's
x travel from its own previous pick (its approach's x leg, pushes ignored) above the least gap:

* **least path**: the window's least path (``bench_window_slack.window_path``, CP-SAT, one worker),
  its groups chosen by dynamic programming along it (the least gaps of item 21's cases);
* **race**: ``best``'s race (``population_above=0``) at ``MaxIterations(--iters)``, planner seed 0;
* **path start**: a plan that follows the least path: each group's window picks in the path's
  order with the path's groups (the two arms alternating where both reach), then every other fruit
  inserted where the simulated makespan is least (every group, arm and position);
* **path start + LNS**: the shipped LNS from it for ``--iters`` iterations (planner seed 0);
* **race + path start**: ``best``'s race with the path start as one more start (``--iters``).

Everything stops on iterations: the same figures on every machine.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from bench_window_slack import binding_window, window_path

from harvestplan.planners.best import BestPlanner
from harvestplan.planners.cpsat_model import Relaxation, relaxation
from harvestplan.planners.lns import LNSParams, improve
from harvestplan.planners.state import PlanningState, plan_from_arrays
from harvestplan.planners.stop import MaxIterations, StoppingCriterion
from harvestplan.planners.warmup import warm_up
from harvestplan.planners.window_bound import window_gap_cases, window_gaps_s
from harvestplan.robot.io import paper_robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.generators import make_scene
from harvestplan.sim.plan import execute_plan

Queues = tuple[np.ndarray, np.ndarray, np.ndarray]


def path_groups(rel: Relaxation, win: np.ndarray, order: list[int]) -> list[int]:
    """The groups along ``order`` whose gaps (item 21's cases) sum least: dynamic programming over the path."""
    same, cross, mem = window_gap_cases(rel, win)
    num_groups = len(rel.groups)
    cost = np.where(mem[:, order[0]], 0.0, np.inf)
    back = []
    for a, b in zip(order, order[1:], strict=False):
        step = np.array([[cost[g] + (same[g, a, b] if g == h else cross[g, h, a, b]) for g in range(num_groups)]
                         for h in range(num_groups)])  # [to h, from g]
        step[~mem[:, b]] = np.inf
        back.append(step.argmin(axis=1))
        cost = step.min(axis=1)
    g = int(np.argmin(cost))
    labels = [g]
    for arg in reversed(back):
        g = int(arg[g])
        labels.append(g)
    return labels[::-1]


def _arrays(queues: list[list[tuple[int, int]]], cap: int) -> Queues:
    """Kernel-form queues of per-group (fruit, arm) lists."""
    qf, qa = np.full((len(queues), cap), -1, dtype=np.int64), np.full((len(queues), cap), -1, dtype=np.int64)
    for g, q in enumerate(queues):
        for i, (f, a) in enumerate(q):
            qf[g, i], qa[g, i] = f, a
    return qf, qa, np.array([len(q) for q in queues], dtype=np.int64)


def path_start(state: PlanningState, rel: Relaxation, win: np.ndarray, order: list[int]) -> Queues:
    """The plan that follows the least path (module docstring); the other fruits by simulated cheapest insertion."""
    off, cap = state.grp_off, len(rel.fruits) + 1
    queues: list[list[tuple[int, int]]] = [[] for _ in range(state.num_groups)]
    last: dict[int, int] = {}
    for k, g in zip(order, path_groups(rel, win, order), strict=True):
        f = int(rel.fruits[win[k]])
        arms = [a for a in range(off[g], off[g + 1]) if state.reach[f, a]]
        last[g] = arms[0] if len(arms) == 1 else next(a for a in arms if a != last.get(g))
        queues[g].append((f, last[g]))
    inside = {int(rel.fruits[i]) for i in win}
    for f in (int(f) for f in rel.fruits if int(f) not in inside):
        options = [(g, a, p) for g in range(state.num_groups) for a in range(off[g], off[g + 1]) if state.reach[f, a]
                   for p in range(len(queues[g]) + 1)]
        trial = [[*queues[:g], queues[g][:p] + [(f, a)] + queues[g][p:], *queues[g + 1:]] for g, a, p in options]
        queues = min(trial, key=lambda qs: state.makespan(*_arrays(qs, cap)))
    return _arrays(queues, cap)


class PathStartBest(BestPlanner):
    """``best``'s race with the window's path start as one more start."""

    def __init__(self, path: Queues, **kw: Any) -> None:  # noqa: ANN401 - BestPlanner's options
        super().__init__(**kw)
        self.path = path

    def starts(self, state: PlanningState, rng: np.random.Generator, stop: StoppingCriterion) -> list[Queues]:
        """The race's starts and the path start."""
        return [*super().starts(state, rng, stop), self.path]


def window_row(label: str, state: PlanningState, rel: Relaxation, win: np.ndarray, result: Any) -> str:  # noqa: ANN401
    """One row: the run's window picks, cross transitions and gaps (module docstring)."""
    robot, gap, pos = state.robot, window_gaps_s(rel, win), state.pos
    local = {int(rel.fruits[i]): k for k, i in enumerate(win)}
    last_x: dict[int, float] = {}
    picks = []
    for a in sorted(result.trace.attempts, key=lambda a: a.grasp_end_s):
        f, arm = int(a.fruit_id), int(a.arm_id)
        ext = axis_time(float(pos[f, 1]), robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2)
        t_x = axis_time(float(pos[f, 0] - last_x.get(arm, pos[f, 0])), robot.axis_x.v_max_mps, robot.axis_x.a_max_mps2)
        last_x[arm] = float(pos[f, 0])
        if f in local:
            picks.append((a.grasp_end_s - robot.t_grasp_s - ext, a.grasp_end_s, a.start_s, local[f],
                          int(state.arm_group[arm]), t_x))
    picks.sort()
    wait = appr = least = x_over = 0.0
    for (_s1, g1, _st1, k1, _h1, _x1), (s2, _g2, st2, k2, _h2, x2) in zip(picks, picks[1:], strict=False):
        wait, appr = wait + max(0.0, st2 - g1), appr + s2 - max(st2, g1)
        least, x_over = least + gap[k1, k2], x_over + max(0.0, x2 - gap[k1, k2])
    groups = [p[4] for p in picks]
    cross = sum(a != b for a, b in zip(groups, groups[1:], strict=False))
    return (f"| {label} | {result.makespan_s:.2f} | {groups.count(0)} / {groups.count(1)} | {cross} | "
            f"{wait:.2f} | {appr:.2f} | {least:.2f} | {x_over:.2f} |")


def scene_rows(spec: str, iters: int, dtime: float) -> list[str]:
    """The rows of one scene (module docstring)."""
    family, n, seed = spec.split(":")
    robot = paper_robot()
    scene = make_scene(robot, int(n), np.random.default_rng(int(seed)), family)
    state = PlanningState.from_scene(robot, scene)
    rel = relaxation(state)
    win, value, heads = binding_window(rel)
    bound, status, order = window_path(rel, win, heads, dtime)
    labels = path_groups(rel, win, order)
    cross = sum(a != b for a, b in zip(labels, labels[1:], strict=False))
    out = [f"| {spec}: window of {len(win)}, item 21 {value:.2f} s; least path | {bound:.2f} ({status}) | "
           f"{labels.count(0)} / {labels.count(1)} | {cross} | - | - | - | - |"]
    stop = MaxIterations(iters)
    race = BestPlanner(population_above=0.0).plan_state(state, np.random.default_rng(0), stop)[0]
    out.append(window_row("race", state, rel, win, execute_plan(robot, scene, race)))
    start = path_start(state, rel, win, order)
    out.append(window_row("path start", state, rel, win, execute_plan(robot, scene, plan_from_arrays(*start))))
    qf, qa, ql, _ms, _moves = improve(state, *start, np.random.default_rng(0), MaxIterations(iters), LNSParams())
    out.append(window_row("path start + LNS", state, rel, win, execute_plan(robot, scene, plan_from_arrays(qf, qa, ql))))
    both = PathStartBest(start, population_above=0.0).plan_state(state, np.random.default_rng(0), MaxIterations(iters))[0]
    out.append(window_row("race + path start", state, rel, win, execute_plan(robot, scene, both)))
    return out


def main() -> None:
    """Print one markdown table, five rows per scene."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default="overlap:100:3100,overlap:100:1001")
    ap.add_argument("--iters", type=int, default=2000)
    ap.add_argument("--path-dtime", type=float, default=10.0)
    args = ap.parse_args()
    warm_up()
    print("| plan | makespan s | window picks U / D | cross transitions | wait s | approach s | least gaps s | "
          "arm x travel above the least gap s |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in [s for s in args.scenes.split(",") if s]:
        print("\n".join(scene_rows(spec, args.iters, args.path_dtime)), flush=True)


if __name__ == "__main__":
    main()
