"""Continuous motion along a row: the platform drives at a constant speed while the arms pick.

The whole row runs in one :class:`~harvestplan.sim.simulator.Simulator` with
``platform_speed_mps = v``: the kernel works in the platform frame, where every fruit's x
moves at ``-v``; an arm intercepts its fruit and tracks it through extension and grasp
(:func:`harvestplan.sim.core.commit`, docs/model.md sec. 9). At time 0 the robot's window covers
the row's first metre(s), as at stop-and-go's first stop; a fruit is detected when it enters
the window (its appear time) and is missed once no arm could track it any more.

The speed is one number, or a :class:`~harvestplan.sim.platform_profile.SpeedProfile` that
changes it along the row (the planner's speed per stretch of row: :func:`harvestplan.rows.tuning.choose_profile`).

The planner must decide online (an :class:`~harvestplan.planners.base.OnlinePlanner`: the
window slides, and every decision is taken on the fruit in it); offline planners are not
supported in this mode. A decision the kernel cannot carry out (the fruit would leave the
arm's reach during tracking) is a pass, after which the group waits for its next event
(:meth:`Simulator.yield_turn`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import OnlinePlanner, Planner, run_online
from harvestplan.robot.description import Robot
from harvestplan.rows.result import RowResult, StopRecord
from harvestplan.rows.windows import window_m
from harvestplan.scene.row import Row
from harvestplan.scene.scene import Scene
from harvestplan.sim.platform_profile import SpeedProfile
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import is_picked


def moving_scene(robot: Robot, row: Row, speed_mps: float | SpeedProfile, lead_m: float = 0.0) -> tuple[Scene, float]:
    """The row in the platform frame at time 0, with each fruit's entry into the window as its appear time.

    Args:
        robot: The design.
        row: The row (world frame).
        speed_mps: Platform speed (one, or a profile).
        lead_m: Length of row already inside the window at time 0 (0: the window just before
            the row; the window's length: the window over the row's first metre(s), as at
            stop-and-go's first stop).

    Returns ``(scene, p0_m)``: ``p0_m`` is the platform's position at time 0.
    """
    x_lo, x_hi = window_m(robot)
    if not 0.0 <= lead_m <= x_hi - x_lo:
        raise HarvestPlanError(f"lead_m must be in [0, window length {x_hi - x_lo:g} m], got {lead_m}")
    p0 = -x_hi + lead_m  # the window's right end lead_m into the row
    sc = row.scene
    off = np.array([p0, 0.0, 0.0])
    pos = sc.positions_m - off
    if isinstance(speed_mps, SpeedProfile):
        appear = np.maximum(0.0, speed_mps.time_at_s(pos[:, 0] - x_hi))
        name = f"{row.name}@profile{speed_mps.max_speed_mps:g}mps"
    else:
        appear = np.maximum(0.0, (pos[:, 0] - x_hi) / speed_mps)
        name = f"{row.name}@{speed_mps:g}mps"
    return Scene(pos, sc.attempts_needed, sc.drop_attempt, appear, sc.observed_m - off, name=name), p0


def run_continuous(robot: Robot, row: Row, planner: Planner, speed_mps: float | SpeedProfile, *, seed: int = 0,
                   lead_m: float = 0.0, replay: Sequence[StopRecord] | None = None, replay_clock: bool = False,
                   replay_defer: Sequence[tuple[float, tuple[int, ...], float]] | None = None) -> RowResult:
    """Drive ``row`` at ``speed_mps`` (one speed or a profile) with ``planner`` deciding online (see the module docstring).

    With ``replay`` (a stop-and-go run's stops, by ``planner``), the arms follow those stops'
    window plans instead of deciding online (rows/replay.py; ``speed_mps`` a profile); with
    ``replay_clock`` no pick is decided before its window plan decided it, counted from the
    stop's arrival, and ``replay_defer`` are its deferred picks per stop
    (:func:`harvestplan.rows.replay.replay_queues`).
    """
    if replay is None and not isinstance(planner, OnlinePlanner):
        raise HarvestPlanError(f"planner {planner.name!r} plans offline; continuous motion needs an online planner "
                               "(greedy, nearest, random, ppo)")
    top = speed_mps.max_speed_mps if isinstance(speed_mps, SpeedProfile) else speed_mps
    if not 0.0 < top < robot.axis_x.v_max_mps:
        raise HarvestPlanError(f"platform speed must be > 0 and below the arms' x speed {robot.axis_x.v_max_mps} m/s, "
                               f"got {top}")
    if top > robot.platform_or_default.v_max_mps:
        raise HarvestPlanError(f"platform speed {top} m/s exceeds the platform's v_max_mps "
                               f"{robot.platform_or_default.v_max_mps}")
    scene, p0 = moving_scene(robot, row, speed_mps, lead_m)
    sim = Simulator(robot, scene, k_max=4 * scene.num_fruits + 2000, platform_speed_mps=speed_mps)
    reachable = int((~sim.unreachable).sum())
    if replay is None:
        assert isinstance(planner, OnlinePlanner)  # refused above otherwise
        res = run_online(planner, robot, scene, seed=seed, sim=sim, yield_on_pass=True).result
    else:
        from harvestplan.rows.replay import drive_replay, replay_queues

        if not isinstance(speed_mps, SpeedProfile):
            raise HarvestPlanError("replaying stop-and-go's window plans needs a speed profile (rows/replay.py)")
        drive_replay(sim, replay_queues(robot, replay, speed_mps, p0, clock=replay_clock, defer=replay_defer))
        res = sim.result()
    status = sim.status
    picked = is_picked(status, robot.num_arms)
    assert res.trace is not None
    dropped = int(sum(1 for a in res.trace.attempts if a.dropped))
    rule = {"speed_mps": float(speed_mps) if not isinstance(speed_mps, SpeedProfile) else float(speed_mps.travel_m(res.makespan_s)) / max(res.makespan_s, 1e-9),
            "lead_m": float(lead_m), "start_x_m": float(p0)}
    if isinstance(speed_mps, SpeedProfile):
        rule.update(profile_min_mps=min(speed_mps.speeds_mps), profile_max_mps=speed_mps.max_speed_mps)
    return RowResult("continuous", planner.name, rule, row.num_fruits, reachable,
                     int(picked.sum()), dropped, res.attempts, res.makespan_s, res.makespan_s,
                     tuple(float(b) for b in res.arm_busy_s), res.planning_time_s, (), row.scene.positions_m[picked, 0].copy(),
                     platform_path(speed_mps, p0, res.makespan_s))


def platform_path(speed_mps: float | SpeedProfile, start_x_m: float, end_s: float) -> np.ndarray:
    """The platform's world x over ``[0, end_s]``: ``[P, 2]`` rows ``(t_s, x_m)`` at each speed change and at the end."""
    if isinstance(speed_mps, SpeedProfile):
        t = np.array([x for x in speed_mps.start_s if x < end_s] + [end_s])
        return np.column_stack([t, start_x_m + np.asarray(speed_mps.travel_m(t), float)])
    return np.array([[0.0, start_x_m], [end_s, start_x_m + speed_mps * end_s]])
