"""Continuous motion on stop-and-go's own clock: the *clocked* release family (chooser 4, session 7).

Session 6's release profiles (rows/replay.py) replay stop-and-go's window plans under motion,
but each group takes its next planned pick as soon as it is free. The arms are free earlier than
standing still (they approach the next window's fruit while the platform arrives), so the groups
run ahead of the plan by different amounts, the order in which beams take the shared vertical
guide changes, and the waits for the other group's grasp (``other_group_aeg``) grow: on 4x2 at
60 fruit/m one beam ended a window 23 s behind its plan and the window's last picks left reach
(docs/rows.md, session 7). A *clocked* replay keeps the window plan's clock: no pick is decided
before the time stop-and-go decided it, counted from the stop's arrival
(``run_continuous(..., replay_clock=True)``). Every window then runs as it ran standing still,
and the platform still leaves at the window's last grasp, so retraction and placement overlap
the drive on.

The hold at each stop creeps a micrometre, into the stop or past it (:func:`hold_switch_s`): a
fruit exactly at its arm's ``x_max`` (fruit piles up on tree boxes' edges) enters that arm's
reach only at the end of a creep into the stop, one exactly at its arm's ``x_min`` leaves reach as
a creep past the stop begins. Where a stop's plan has both, the hold creeps 0.4 nm (within the
simulator's reach tolerance) into the stop and then past it, switching between the two fruit's
picks, or defers the ``x_max`` picks that come too early. The hold lasts until the window's last
grasp, or its last placement less the drive on (:func:`hold_base_s`), so every window starts with
the arms at rest as stop-and-go's did.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.robot.kinematics import axis_time
from harvestplan.rows.replay import CLOCK_CRAWL_M, CRAWL_M, EXTEND_ROUNDS, EXTEND_S, lost_per_stop
from harvestplan.rows.result import RowResult, StopRecord
from harvestplan.rows.tuning import SpeedCandidate
from harvestplan.rows.windows import window_m
from harvestplan.sim.platform_profile import SpeedProfile

SWITCH_MARGIN_S = 1e-6  # the hold turns from into to past this long after the x_min fruit's last grasp


def hold_switch_s(robot: Robot, stops: Sequence[StopRecord], pos_m: np.ndarray,
                  crawl_m: float = CRAWL_M) -> tuple[np.ndarray, list[tuple[float, tuple[int, ...], float]], np.ndarray]:
    """Per stop, when the hold turns from creeping into the stop to creeping past it (from the arrival).

    Returns ``(switch_s, hold, extra_s)``; ``hold`` per stop ``(defer_s, deferred picks, crawl_m)`` for
    :func:`harvestplan.rows.replay.replay_queues`: the creep is ``crawl_m`` (a micrometre) except
    where the hold switches, where it is :data:`CLOCK_CRAWL_M`, below the simulator's 1e-9 m reach
    tolerance (a creep that small reads times back from positions only to milliseconds).
    ``switch_s``: ``inf``, into the stop throughout (the default; also where the stop's plan has no fruit at its arm's ``x_max``); 0, past it throughout
    (some planned fruit at its arm's ``x_max``, none at its arm's ``x_min``). Where the plan has
    both: a fruit at its arm's ``x_max`` enters reach at the switch, so the switch should come before
    its extension starts; a fruit at its arm's ``x_min`` can be decided only until the switch less
    its extension and grasp (it may still be tracked after the switch, within the simulator's reach
    tolerance, since the creep is below it). The switch is the middle of that interval; where there
    is none, its start, and the ``x_max`` fruit that come too early are picked after the group's
    other picks of the stop, not before the switch (``defer_s`` and those picks' indices), the hold
    lengthened by their pick times standing still (``extra_s``).
    """
    lo = np.array([a.x_min_m for a in robot.arms])
    hi = np.array([a.x_max_m for a in robot.arms])
    switch, extra = np.full(len(stops), np.inf), np.zeros(len(stops))
    defer: list[tuple[float, tuple[int, ...], float]] = [(np.inf, (), crawl_m)] * len(stops)
    for k, s in enumerate(stops):
        if not s.picks:
            continue
        f, a = (np.array(v) for v in zip(*s.picks))
        xs = pos_m[f, 0] - s.platform_x_m
        far, near = xs >= hi[a] - 2 * crawl_m, xs <= lo[a] + 2 * crawl_m
        if not far.any():
            continue
        if not near.any():
            switch[k] = 0.0
            continue
        if len(s.pick_grasp_end_s) != len(s.picks) or len(s.pick_decided_s) != len(s.picks):
            continue
        dec, ge = np.asarray(s.pick_decided_s), np.asarray(s.pick_grasp_end_s)
        t_ext = np.array([axis_time(y, robot.axis_y.v_max_mps, robot.axis_y.a_max_mps2) for y in pos_m[f, 1]])
        ext_start = ge - t_ext - robot.t_grasp_s
        earliest = float(np.max((dec + t_ext)[near])) + robot.t_grasp_s + SWITCH_MARGIN_S
        latest = float(np.min(ext_start[far])) - SWITCH_MARGIN_S
        if earliest <= latest:
            switch[k] = 0.5 * (earliest + latest)
            defer[k] = (np.inf, (), CLOCK_CRAWL_M)
            continue
        switch[k] = earliest
        late = far & (ext_start < earliest)
        defer[k] = (earliest, tuple(int(j) for j in np.flatnonzero(late)), CLOCK_CRAWL_M)
        group = robot.arm_group[a]
        need = [max(earliest, float(ge[group == g].max())) + float((ge - dec)[late & (group == g)].sum())
                for g in np.unique(group[late])]
        extra[k] = max(0.0, max(need) - s.grasp_end_s)  # added to the hold's base (at least the last grasp)
    return switch, defer, extra


def clocked_lead_m(robot: Robot) -> float:
    """Row inside the window at time 0 for a clocked run: the window's length less the creep, so that the platform
    starts where stop-and-go's first stop's creep starts (stop-and-go's clock starts at that stop too)."""
    x_lo, x_hi = window_m(robot)
    return (x_hi - x_lo) - CRAWL_M


def hold_base_s(stops: Sequence[StopRecord], cap_mps: float) -> np.ndarray:
    """Per stop, how long a clocked run holds it before any round: until its last grasp, or until its last placement
    less the drive to the next stop at ``cap_mps``, whichever is later (0 for a stop with no attempt, driven through).

    Leaving at the last grasp, the arms retract and place while the platform drives on; where that
    takes longer than the drive (half-window steps: 2.5 s at 0.2375 m/s against up to 5 s), the next
    window would start with an arm still placing, later than its plan. Leaving no earlier than the
    last placement less the drive, every window starts with the arms at rest where stop-and-go's did.
    """
    worked = [k for k, s in enumerate(stops) if s.grasp_end_s > 0]
    out = np.zeros(len(stops))
    for i, k in enumerate(worked):
        s = stops[k]
        nxt = stops[worked[i + 1]] if i + 1 < len(worked) else None
        drive_s = (nxt.platform_x_m - s.platform_x_m) / cap_mps if nxt is not None else np.inf
        out[k] = max(s.grasp_end_s, s.dwell_s - drive_s)
    return out


def clocked_profile(stops: Sequence[StopRecord], crawl_m: float | Sequence[float], start_x_m: float, length_m: float,
                    cap_mps: float,
                    switch_s: np.ndarray, extra_s: np.ndarray | None = None) -> SpeedProfile:
    """Stop-and-go's ``stops`` driven without stopping, each held for :func:`hold_base_s` (plus ``extra_s``).

    From ``start_x_m`` the platform drives at ``cap_mps`` to ``crawl_m`` before each stop and holds
    there for the stop's :func:`hold_base_s` plus ``extra_s``: creeping ``crawl_m`` into the stop until
    ``switch_s`` and ``crawl_m`` past it for the rest (:func:`hold_switch_s`; a switch at 0 skips
    the first creep at ``cap_mps``); a stop with no attempt is driven through; after the last stop
    at ``cap_mps`` to ``length_m`` of travel. ``crawl_m``: one creep, or one per stop.
    """
    edges, speeds = [0.0], []

    def seg(to_m: float, v_mps: float) -> None:
        if to_m > edges[-1] + 1e-12:
            edges.append(to_m)
            speeds.append(v_mps)

    base = hold_base_s(stops, cap_mps)
    crawls = np.broadcast_to(np.asarray(crawl_m, float), (len(stops),))
    for k, s in enumerate(stops):
        if s.grasp_end_s <= 0:
            continue
        crawl_m = float(crawls[k])
        b = s.platform_x_m - start_x_m - crawl_m
        seg(b, cap_mps)
        b = max(b, edges[-1])
        sw = float(switch_s[k])
        hold = float(base[k]) + (float(extra_s[k]) if extra_s is not None else 0.0)
        if sw <= 0:
            seg(b + crawl_m, cap_mps)
            edges.append(edges[-1] + crawl_m)
            speeds.append(min(cap_mps, crawl_m / hold))
        elif sw >= hold:
            edges.append(b + crawl_m)
            speeds.append(min(cap_mps, crawl_m / hold))
        else:
            edges += [b + crawl_m, b + 2 * crawl_m]
            speeds += [min(cap_mps, crawl_m / sw), min(cap_mps, crawl_m / (hold - sw))]
    if length_m > edges[-1] + 1e-9 or not speeds:
        edges.append(max(length_m, edges[-1] + CRAWL_M))
        speeds.append(cap_mps)
    return SpeedProfile.from_pace(np.array(edges), np.array(speeds))


def clocked_rounds(robot: Robot, stops: Sequence[StopRecord], pos_m: np.ndarray, need: float,
                   run: Callable[[SpeedProfile, list[tuple[float, tuple[int, ...], float]]], RowResult], start_x_m: float, travel_m: float,
                   cap_mps: float, rounds: int = EXTEND_ROUNDS) -> list[tuple[SpeedCandidate, SpeedProfile, RowResult]]:
    """The clocked family: stop-and-go's plan held to each last grasp, then up to ``rounds`` rounds in which
    every stop that lost fruit of its plan is held :data:`EXTEND_S` longer, until the run reaches ``need``.

    ``run(profile, defer)`` runs a profile with the clocked replay of ``stops`` and those deferred picks.
    A candidate's ``scale`` is the time the stops are held in the first round over the time they are
    held (1 in the first round).
    """
    switch, defer, extra = hold_switch_s(robot, stops, pos_m)
    x_m = pos_m[:, 0]
    held = float(hold_base_s(stops, cap_mps).sum() + extra.sum())
    base = float(extra.sum())
    out = []
    for _ in range(rounds + 1):
        prof = clocked_profile(stops, [h[2] for h in defer], start_x_m, travel_m, cap_mps, switch, extra)
        r = run(prof, defer)
        scale = held / max(held + float(extra.sum()) - base, 1e-12)
        out.append((SpeedCandidate(r.rule["speed_mps"], r.fruit_per_s, r.share_of_reachable, min(prof.speeds_mps), scale,
                                   "clocked", 0.0), prof, r))
        lost = lost_per_stop(stops, x_m, r.picked_x_m)
        if r.share_of_reachable >= need - 1e-12 or not lost.any():
            break
        extra = extra + EXTEND_S * (lost > 0)
    return sorted(out, key=lambda c: c[0].scale)
