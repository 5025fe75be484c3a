"""The arrays a run starts from, built from the robot and the scene (the simulator's set-up).

The robot's parts (:func:`robot_arrays`: the parameter vector ``rp``, the group offsets, each
arm's group and the start of arms and beams) are built once per robot and shared by every
simulator of it (kernels never write them); the step limit and, under continuous platform
motion, each fruit's reach and last trackable time depend on the scene.
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.platform_profile import SpeedProfile

K_MAX = 2000  # MODEL.md sec. 5, eq. 7


def step_limit(scene: Scene) -> int:
    """The default step limit for ``scene``: the paper's k_max = 2000, raised for large scenes.

    A scene of n fruits needs at most ``sum(attempts_needed)`` decisions that pick, so
    ``max(K_MAX, 4 * (n + sum(attempts_needed)))`` leaves room for passes and retries: a plan is
    never cut by the limit because the scene is large (the Markov game keeps the paper's 2000).
    """
    return max(K_MAX, 4 * (scene.num_fruits + int(np.sum(scene.attempts_needed))))


def robot_params(robot: Robot, platform_speed_mps: float = 0.0, profile: SpeedProfile | None = None) -> np.ndarray:
    """The kernel's robot parameter vector ``rp`` (layout ``state.RP_*``).

    With a platform speed > 0 (continuous motion) the vector goes on with the speed and each
    arm's x range (``state.RP_VPLAT``, ``state.RP_ARM_X0``), then ``profile``'s segments if the
    speed varies (:mod:`harvestplan.sim.platform_profile`); the stationary vector has 10 entries.
    """
    base = [robot.axis_x.v_max_mps, robot.axis_y.v_max_mps, robot.axis_z.v_max_mps,
            robot.axis_x.a_max_mps2, robot.axis_y.a_max_mps2, robot.axis_z.a_max_mps2,
            robot.d_x_m, robot.d_z_m, robot.t_grasp_s, robot.t_place_s]
    if platform_speed_mps > 0.0:
        base += [float(platform_speed_mps)] + [v for a in robot.arms for v in (a.x_min_m, a.x_max_m)]
        base += profile.params() if profile is not None else []
    return np.array(base, dtype=np.float64)


RobotArrays = tuple[np.ndarray, np.ndarray, np.ndarray, ks.RobotStart]
"""``(rp, grp_off, arm_group, start)`` of :func:`robot_arrays`."""

_ROBOT_ARRAYS: dict[tuple[int, float, SpeedProfile | None], tuple[Robot, RobotArrays]] = {}


def robot_arrays(robot: Robot, v_mps: float,
                 profile: SpeedProfile | None = None) -> RobotArrays:
    """``(rp, grp_off, arm_group, start)`` of ``robot`` (built once per robot and platform speed; kernels never write them).

    ``start`` is the robot's part of a run's start (:func:`harvestplan.sim.state.robot_start`),
    copied by every reset.
    """
    key = (id(robot), v_mps, profile)
    hit = _ROBOT_ARRAYS.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1]
    if len(_ROBOT_ARRAYS) >= 64:  # robots come and go in tests and sweeps: keep the cache small
        _ROBOT_ARRAYS.clear()
    start = ks.robot_start(np.array([a.home_x for a in robot.arms]), np.array([g.home_z for g in robot.groups]))
    arrays = (robot_params(robot, v_mps, profile), ks.kernel_array(robot.group_arm_offsets, np.int64),
              ks.kernel_array(robot.arm_group, np.int64), start)
    _ROBOT_ARRAYS[key] = (robot, arrays)
    return arrays


def moving_reach(robot: Robot, pos: np.ndarray) -> np.ndarray:
    """Continuous motion: arm ``a`` reaches fruit ``f`` if y and z are in reach and its x is not already past, ``[n, A]``."""
    reach = np.zeros((len(pos), robot.num_arms), dtype=bool)
    for a, arm in enumerate(robot.arms):
        p = np.array(pos, dtype=np.float64, copy=True)
        p[:, 0] = 0.5 * (arm.x_min_m + arm.x_max_m)
        reach[:, a] = robot.reach_matrix(p)[:, a] & (pos[:, 0] >= arm.x_min_m)
    return reach


def leave_times_s(robot: Robot, pos: np.ndarray, reach: np.ndarray, v_mps: float,
                  profile: SpeedProfile | None = None) -> np.ndarray:
    """Continuous motion: per fruit, the last decision time at which some arm could still track it, ``[n]``.

    A fruit at platform-frame x ``X - v t`` can be tracked by arm ``a`` through extension and
    grasp only while ``X - v t - v (t_ext + t_grasp) >= x_min(a)`` (under a speed profile:
    while ``X - P(t + t_ext + t_grasp) >= x_min(a)``).
    """
    leave = np.full(len(pos), -np.inf)
    for a, arm in enumerate(robot.arms):
        fs = np.flatnonzero(reach[:, a])
        if fs.size == 0:
            continue
        t_ext = np.array([axis_time(y, robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2) for y in pos[fs, 1]])
        if profile is not None:  # one call per arm: the profile's arrays are built once, not per fruit
            last = np.asarray(profile.time_at_s(pos[fs, 0] - arm.x_min_m), np.float64) - (t_ext + robot.t_grasp_s)
        else:
            last = (pos[fs, 0] - arm.x_min_m - v_mps * (t_ext + robot.t_grasp_s)) / v_mps
        leave[fs] = np.maximum(leave[fs], last)
    return leave
