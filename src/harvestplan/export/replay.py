"""The reference replayer of plan files: the executable definition of ``harvestplan-plan/2``.

A controller replays a plan file in one of two ways, and both are defined here:

* **Linear** (:func:`linear_positions`): join each arm's timed ``waypoints`` with straight
  lines (linear interpolation in time, every axis independently). Waypoints share one time
  grid for all arms: every instant a move starts or ends, plus samples at most
  ``motion.waypoint_max_gap_s`` apart while any axis moves. Because all arms share the grid
  and every waypoint is an exact point of the profile, the gaps between neighbouring arms
  and beams are linear between grid points, so linear replay keeps ``d_x`` and ``d_z``
  wherever the waypoints do (:func:`check_linear_safety` checks exactly that, from the file
  alone). Linear replay differs from the profile by at most
  ``motion.linear_replay_max_error_m`` (``a_max * gap**2 / 8`` per axis).
* **Profile** (:func:`profile_positions`): run each ``moves`` entry as the rest-to-rest
  trapezoidal profile named in ``motion.profile`` with the axis limits in ``motion.axes``
  (``harvestplan.robot.kinematics``, the package's one time model). This is exactly what the
  simulator commands; the waypoints are samples of it.

A beam's z moves are listed under each of its arms, so both arms of a beam replay one z.
Positions: x along the row, y extension (0 = retracted), z height; metres and seconds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harvestplan.errors import PlanError
from harvestplan.robot.kinematics import axis_progress

PROFILE = "trapezoid-rest-to-rest"
INTERPOLATION = "linear"
WAYPOINT_MAX_GAP_S = 0.08
SAFETY_TOL_M = 2e-9  # waypoints are written to 1e-9 m


def axis_samples(moves: list[dict[str, Any]], start_m: float, v_max: float, a_max: float,
                 times_s: np.ndarray) -> np.ndarray:
    """Position of one axis at ``times_s`` (sorted), from its rest-to-rest moves in time order.

    Args:
        moves: Entries with ``start_s``, ``duration_s``, ``from_m``, ``to_m`` of this axis only.
        start_m: Position before the first move.
        v_max, a_max: The axis limits of the profile.
        times_s: Sorted sample times, shape ``[k]``.

    Returns:
        Positions, shape ``[k]``.
    """
    t = np.asarray(times_s, dtype=float)
    pos = np.full(t.shape, float(start_m))
    for m in moves:
        t0, t1 = float(m["start_s"]), float(m["start_s"]) + float(m["duration_s"])
        a, b = float(m["from_m"]), float(m["to_m"])
        lo, hi = np.searchsorted(t, t0, "left"), np.searchsorted(t, t1, "right")
        pos[hi:] = b
        sign = 1.0 if b >= a else -1.0
        dist = abs(b - a)
        for i in range(lo, hi):
            pos[i] = a + sign * axis_progress(dist, v_max, a_max, t[i] - t0)
    return pos


def _axis_moves(arm: dict[str, Any], axis: str) -> list[dict[str, Any]]:
    return sorted((m for m in arm["moves"] if m["axis"] == axis), key=lambda m: m["start_s"])


def profile_positions(content: dict[str, Any], arm_index: int, times_s: np.ndarray) -> np.ndarray:
    """End-effector positions of one arm at ``times_s`` (sorted) by the exact profile, shape ``[k, 3]``."""
    motion, arm = content["motion"], content["arms"][arm_index]
    home = arm["home_m"]
    cols = []
    for i, axis in enumerate("xyz"):
        lim = motion["axes"][axis]
        cols.append(axis_samples(_axis_moves(arm, axis), home[i], lim["v_max_mps"], lim["a_max_mps2"], times_s))
    return np.stack(cols, axis=1)


def linear_positions(content: dict[str, Any], arm_index: int, times_s: np.ndarray) -> np.ndarray:
    """End-effector positions of one arm at ``times_s`` by linear interpolation of its waypoints, ``[k, 3]``."""
    wp = content["arms"][arm_index]["waypoints"]
    t = np.asarray(wp["t_s"], dtype=float)
    return np.stack([np.interp(times_s, t, np.asarray(wp[k], dtype=float)) for k in ("x_m", "y_m", "z_m")], axis=1)


def waypoint_grid(moves_by_arm: list[list[dict[str, Any]]], axes: dict[str, dict[str, float]],
                  gap_s: float = WAYPOINT_MAX_GAP_S) -> np.ndarray:
    """The shared time grid of the waypoints, shape ``[k]``, sorted.

    It holds 0, every move's start and end, the ends of its acceleration and the start of its
    deceleration (between them the profile is linear: cruise at ``v_max``), and samples at most
    ``gap_s`` apart inside the acceleration and deceleration phases.
    """
    pts = [np.zeros(1)]
    for moves in moves_by_arm:
        for m in moves:
            t0, dur = float(m["start_s"]), float(m["duration_s"])
            lim = axes[m["axis"]]
            ramp = min(lim["v_max_mps"] / lim["a_max_mps2"], dur / 2.0)
            k = max(1, int(np.ceil(ramp / gap_s)))
            ramp_pts = ramp * np.arange(k + 1) / k
            pts.append(t0 + ramp_pts)
            pts.append(t0 + dur - ramp_pts)
    return np.unique(np.round(np.concatenate(pts), 9))


def check_linear_safety(content: dict[str, Any]) -> list[str]:
    """Safety violations of linear replay, from the file alone (no simulator): empty when safe.

    Checks at the union of all arms' waypoint times (between them every gap is linear, so
    this is exact for linear replay): each arm inside its reach (``motion.arms``), arms of a
    beam in order and at least ``d_x`` apart, both arms of a beam at one z, neighbouring beams
    at least ``d_z`` apart.
    """
    motion, arms = content["motion"], content["arms"]
    times = np.unique(np.concatenate([np.asarray(a["waypoints"]["t_s"], dtype=float) for a in arms]))
    pos = [linear_positions(content, i, times) for i in range(len(arms))]
    d_x, d_z, tol = motion["safety"]["d_x_m"], motion["safety"]["d_z_m"], SAFETY_TOL_M
    out = []
    for i, (p, reach) in enumerate(zip(pos, motion["arms"])):
        for k, (lo, hi) in enumerate((reach["x_m"], reach["y_m"], reach["z_m"])):
            bad = np.flatnonzero((p[:, k] < lo - tol) | (p[:, k] > hi + tol))
            if len(bad):
                out.append(f"arm {i} leaves its reach on {'xyz'[k]} ([{lo}, {hi}] m) at t = {times[bad[0]]:.3f} s")
    beams = [g["arm_ids"] for g in motion["groups"]]
    for ids in beams:
        for a, b in zip(ids, ids[1:]):
            gap = pos[b][:, 0] - pos[a][:, 0]
            bad = np.flatnonzero(gap < d_x - tol)
            if len(bad):
                out.append(f"arms {a} and {b} are {gap[bad[0]]:.4f} m apart (d_x {d_x}) at t = {times[bad[0]]:.3f} s")
            dz = np.abs(pos[b][:, 2] - pos[a][:, 2])
            if np.any(dz > tol):
                out.append(f"arms {a} and {b} share a beam but replay different z at t = {times[int(np.argmax(dz))]:.3f} s")
    for up, low in zip(beams, beams[1:]):
        gap = pos[up[0]][:, 2] - pos[low[0]][:, 2]
        bad = np.flatnonzero(gap < d_z - tol)
        if len(bad):
            out.append(f"beams of arms {up[0]} and {low[0]} are {gap[bad[0]]:.4f} m apart (d_z {d_z}) at t = {times[bad[0]]:.3f} s")
    return out


def require_replayable(content: dict[str, Any]) -> None:
    """Raise :class:`PlanError` when linear replay of the file would break reach or a safety distance."""
    problems = check_linear_safety(content)
    if problems:
        raise PlanError(f"linear replay of the plan's waypoints is unsafe: {problems[0]}"
                        + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))
