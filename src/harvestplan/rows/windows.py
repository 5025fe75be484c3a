"""Stop-and-go along a row: the platform stops, the arms work the window, it advances.

Each stop is the stationary model (MODEL.md), unchanged: the fruits within the robot's reach
at the platform's position become an ordinary :class:`~harvestplan.scene.scene.Scene` in the
robot's base frame, any registered planner plans it, and the one simulator
(:func:`harvestplan.sim.plan.execute_plan`) times it. The arms start each window where the
previous one left them (the robot's ready positions are set to the arms' resting positions).
The platform leaves when the window's last placement ends and drives, rest to rest on its
own trapezoidal axis (:meth:`harvestplan.robot.platform.Platform.move_time_s`), to the next
stop whose window holds fruit the arms can reach.

When to advance is the planner's rule (:class:`AdvanceRule`): the step between stops (a
share of the window's length; below 1 the windows overlap and a fruit left at one stop is
offered again at the next) and a dwell cap (groups take no new pick after that long at a
stop; picks already decided run to their end).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner
from harvestplan.planners.stop import MaxRuntime
from harvestplan.robot.description import Robot
from harvestplan.rows.result import RowResult, StopRecord
from harvestplan.scene.row import Row
from harvestplan.scene.scene import Scene
from harvestplan.sim.plan import execute_plan
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import invalid_status, is_picked

TOL_M = 1e-9


@dataclass(frozen=True)
class AdvanceRule:
    """When the platform advances (stop-and-go).

    Attributes:
        step_fraction: Advance by this share of the robot's window length (0 < f <= 1).
        dwell_cap_s: Groups take no new pick after this long at one stop (inf: work the
            window until nothing reachable is left).
    """

    step_fraction: float = 1.0
    dwell_cap_s: float = math.inf

    def __post_init__(self) -> None:
        if not 0.0 < self.step_fraction <= 1.0:
            raise HarvestPlanError(f"step_fraction must be in (0, 1], got {self.step_fraction}")
        if not self.dwell_cap_s > 0:
            raise HarvestPlanError(f"dwell_cap_s must be > 0 (inf for no cap), got {self.dwell_cap_s}")


def window_m(robot: Robot) -> tuple[float, float]:
    """The robot's reach along the row in its base frame: ``(x_lo, x_hi)``."""
    return min(a.x_min_m for a in robot.arms), max(a.x_max_m for a in robot.arms)


def robot_at(robot: Robot, arm_x_m: np.ndarray, beam_z_m: np.ndarray) -> Robot:
    """``robot`` with its ready positions at the given resting arm x ``[A]`` and beam z ``[G]``."""
    groups, a = [], 0
    for g, spec in enumerate(robot.groups):
        arms = []
        for arm in spec.arms:
            arms.append(replace(arm, home_x_m=float(min(max(arm_x_m[a], arm.x_min_m), arm.x_max_m))))
            a += 1
        z = float(min(max(beam_z_m[g], spec.z_min_m), spec.z_max_m))
        groups.append(replace(spec, arms=tuple(arms), home_z_m=z))
    return replace(robot, groups=tuple(groups))


@dataclass
class _RowState:
    """Per-fruit progress along the row (world indices)."""

    attempts: np.ndarray
    picked: np.ndarray
    dropped: np.ndarray
    reachable: np.ndarray


def _window_scene(row: Row, idx: np.ndarray, shift_m: float, st: _RowState, x_lo: float, x_hi: float) -> Scene:
    """The open fruits ``idx`` in the base frame at platform position ``shift_m`` (attempts left)."""
    sc = row.scene
    off = np.array([shift_m, 0.0, 0.0])
    pos = sc.positions_m[idx] - off
    obs = sc.observed_m[idx] - off
    pos[:, 0] = np.clip(pos[:, 0], x_lo, x_hi)
    obs[:, 0] = np.clip(obs[:, 0], x_lo - 1.0, x_hi + 1.0)
    done = st.attempts[idx]
    need = np.maximum(sc.attempts_needed[idx] - done, 1)
    drop = np.where(sc.drop_attempt[idx] > done, sc.drop_attempt[idx] - done, 0)
    return Scene(pos, need, drop, None, obs, name=f"{row.name}@{shift_m:.2f}m")


def _work_window(planner: Planner, robot: Robot, scene: Scene, seed: int, cap_s: float,
                 budget_s: float | None) -> tuple[Simulator, float]:
    """Plan the window, then run the realised plan under the dwell cap; ``(simulator, calc_s)``."""
    out = planner.solve(robot, scene, seed=seed, stop=None if budget_s is None else MaxRuntime(budget_s))
    sim = Simulator(robot, scene)
    execute_plan(robot, scene, out.plan, sim=sim, deadline_s=cap_s)
    return sim, out.result.planning_time_s


def _stops(row: Row, robot: Robot, rule: AdvanceRule) -> list[float]:
    x_lo, x_hi = window_m(robot)
    step = rule.step_fraction * (x_hi - x_lo)
    n = max(0, math.ceil((row.length_m - (x_hi - x_lo)) / step - 1e-9)) + 1
    return [-x_lo + k * step for k in range(n)]


def run_stop_and_go(robot: Robot, row: Row, planner: Planner, rule: AdvanceRule | None = None, *,
                    seed: int = 0, time_budget_s: float | None = None) -> RowResult:
    """Drive ``row`` stop by stop with ``planner`` planning every window (see the module docstring)."""
    rule = AdvanceRule() if rule is None else rule
    platform = robot.platform_or_default
    x_lo, x_hi = window_m(robot)
    n = row.num_fruits
    st = _RowState(np.zeros(n, np.int64), np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool))
    X = row.scene.positions_m[:, 0]
    arm_x = np.array([a.home_x for a in robot.arms])
    beam_z = np.array([g.home_z for g in robot.groups])
    busy = np.zeros(robot.num_arms)
    clock = moving = calc = 0.0
    pending_m, attempts, stops = 0.0, 0, []
    last_p = None
    for k, p in enumerate(_stops(row, robot, rule)):
        if last_p is not None:
            pending_m += p - last_p
        last_p = p
        idx = np.flatnonzero(~st.picked & ~st.dropped & (X >= p + x_lo - TOL_M) & (X <= p + x_hi + TOL_M))
        if idx.size == 0:
            continue
        scene = _window_scene(row, idx, p, st, x_lo, x_hi)
        reach = robot.reach_matrix(scene.positions_m).any(axis=1)
        st.reachable[idx[reach]] = True
        if not reach.any():
            continue
        move = platform.move_time_s(pending_m)
        clock, moving, pending_m = clock + move, moving + move, 0.0
        seed_k = int(np.random.default_rng([seed, k]).integers(2**31))
        sim, c = _work_window(planner, robot_at(robot, arm_x, beam_z), scene, seed_k, rule.dwell_cap_s, time_budget_s)
        res = sim.result()
        calc += c
        status = sim.status
        picked_here = is_picked(status, robot.num_arms)
        st.picked[idx[picked_here]] = True
        st.dropped[idx[(status == invalid_status(robot.num_arms)) & reach]] = True
        assert res.trace is not None
        st.attempts[idx] += np.bincount([a.fruit_id for a in res.trace.attempts], minlength=idx.size)
        ee = sim.arm_positions()
        arm_x, beam_z = ee[:, 0], ee[robot.group_arm_offsets[:-1], 2]
        busy += np.asarray(res.arm_busy_s)
        attempts += res.attempts
        grasp_end = max((a.grasp_end_s for a in res.trace.attempts), default=-1.0)
        picks = tuple((int(idx[a.fruit_id]), int(a.arm_id)) for a in res.trace.attempts)
        decided = tuple(float(a.decided_s) for a in res.trace.attempts)
        grasps = tuple(float(a.grasp_end_s) for a in res.trace.attempts)
        stops.append(StopRecord(float(p), clock, res.makespan_s, move, int(idx.size), int(picked_here.sum()), res.attempts,
                                float(grasp_end), picks, decided, grasps))
        clock += res.makespan_s
    return RowResult("stop-and-go", planner.name, asdict(rule), n, int(st.reachable.sum()), int(st.picked.sum()),
                     int(st.dropped.sum()), attempts, clock, moving, tuple(float(b) for b in busy), calc, tuple(stops),
                     X[st.picked].copy())
