"""Continuous motion that replays stop-and-go's window plans: the platform leaves each stop at its last grasp.

Stop-and-go (rows/windows.py) plans every window standing still and records, per stop, the
attempts its arms made there in the order decided (:attr:`StopRecord.picks`). A *release*
profile (:func:`release_profile`) drives that schedule without stopping: the platform dashes
at the top speed to each stop, creeps its last ``crawl_m`` into the stop's position while the
arms work the window, and leaves when the window's last grasp ended standing still (divided
by a scale). Once a fruit is grasped it is off the tree; retraction and placement need no
fruit in reach, so they overlap the drive to the next stop, where stop-and-go waits for them.

:func:`drive_replay` is the execution rule, the one of a fixed plan (sim/plan.py) under
motion: a group that waits takes its next queue entry the simulator can carry out now; an
entry whose fruit is not in reach yet (the next window, entering during the dash) makes the
group wait for its next event (:meth:`Simulator.yield_turn`); an entry whose fruit is
finished, or whose stop's creep is over, is skipped; a group whose queue runs out is finished.
The timing is the one simulator's: only the order and the arms come from the window plans.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.rows.result import StopRecord
from harvestplan.sim.platform_profile import SpeedProfile
from harvestplan.sim.simulator import Simulator
from harvestplan.sim.state import is_finished

EPS_S = 1e-9


CRAWL_M = 1e-6  # a release profile creeps a micrometre at each stop (1 mm let fruit leave at the window's ends)
CLOCK_CRAWL_M = 4e-10  # a clocked hold creeps less than the simulator's 1e-9 m reach tolerance (rows/clocked_replay.py)
EXTEND_S = 3.0  # the tuning's step: a stop that lost fruit of its plan stays this much longer
EXTEND_ROUNDS = 6  # and at most this many rounds


def creep_after(stops: Sequence[StopRecord], x_m: np.ndarray, window: tuple[float, float],
                crawl_m: float = CRAWL_M) -> list[bool]:
    """Per stop, whether the creep goes just past the stop (else just into it, the default).

    A fruit exactly at the window's far end (trees' fruit is clipped to their box, so a
    window edge on a box edge has several) enters reach only once the platform is at the
    stop: creeping into the stop, it would come as the creep ends. Creeping past it keeps
    that fruit in reach and loses one exactly at the near end instead; so past only where the
    stop's plan has a fruit at the far end and none at the near end.
    """
    x_lo, x_hi = window
    out = []
    for s in stops:
        xs = x_m[[f for f, _ in s.picks]] - s.platform_x_m
        far, near = bool(np.any(xs >= x_hi - 2 * crawl_m)), bool(np.any(xs <= x_lo + 2 * crawl_m))
        out.append(far and not near)
    return out


def creep_after_arms(robot: Robot, stops: Sequence[StopRecord], x_m: np.ndarray, crawl_m: float = CRAWL_M) -> list[bool]:
    """:func:`creep_after` with each planned pick's own arm's reach instead of the window's ends.

    A fruit exactly at its arm's ``x_max`` (a left arm's right limit: 1.0 m on a 1.2 m beam, inside
    the window) enters that arm's reach only at the end of a creep into the stop; one exactly at
    its arm's ``x_min`` leaves as a creep past the stop begins. Past only where some pick of the
    stop's plan is at its arm's ``x_max`` and none at its arm's ``x_min``.
    """
    lo = np.array([a.x_min_m for a in robot.arms])
    hi = np.array([a.x_max_m for a in robot.arms])
    out = []
    for s in stops:
        if not s.picks:
            out.append(False)
            continue
        f, a = (np.array(v) for v in zip(*s.picks))
        xs = x_m[f] - s.platform_x_m
        far, near = bool(np.any(xs >= hi[a] - 2 * crawl_m)), bool(np.any(xs <= lo[a] + 2 * crawl_m))
        out.append(far and not near)
    return out


def release_profile(stops: Sequence[StopRecord], scale: float, crawl_m: float, start_x_m: float, length_m: float,
                    cap_mps: float, after: Sequence[bool] | None = None,
                    extra_s: Sequence[float] | np.ndarray | None = None) -> SpeedProfile:
    """Stop-and-go's ``stops`` driven without stopping, leaving each at its last grasp (see the module docstring).

    From ``start_x_m`` the platform drives at ``cap_mps`` to ``crawl_m`` before each stop (or
    to the stop, where ``after``), creeps ``crawl_m`` in ``grasp_end_s / scale`` plus that
    stop's ``extra_s`` (a stop with no attempt: at ``cap_mps``), and drives on; after the last
    stop at ``cap_mps`` to ``length_m`` of travel.
    """
    edges, speeds = [0.0], []
    for k, s in enumerate(stops):
        past = bool(after[k]) if after is not None else False
        b = max(s.platform_x_m - start_x_m - (0.0 if past else crawl_m), edges[-1])
        if b > edges[-1] + 1e-12:
            edges.append(b)
            speeds.append(cap_mps)
        edges.append(b + crawl_m)
        dwell_s = s.grasp_end_s / scale + (float(extra_s[k]) if extra_s is not None else 0.0)
        speeds.append(min(cap_mps, crawl_m / dwell_s) if s.grasp_end_s > 0 else cap_mps)
    if length_m > edges[-1] + 1e-9 or not speeds:
        edges.append(max(length_m, edges[-1] + crawl_m))
        speeds.append(cap_mps)
    return SpeedProfile.from_pace(np.array(edges), np.array(speeds))


def lost_per_stop(stops: Sequence[StopRecord], x_m: np.ndarray, picked_x_m: np.ndarray) -> np.ndarray:
    """Per stop, how many fruit of its plan a run did not pick (fruit told apart by their x, counted with repeats)."""
    left = Counter(np.asarray(picked_x_m, float).tolist())
    out = np.zeros(len(stops), np.int64)
    for k, s in enumerate(stops):
        for f in dict.fromkeys(f for f, _ in s.picks):
            x = float(x_m[f])
            if left[x] > 0:
                left[x] -= 1
            else:
                out[k] += 1
    return out


def replay_queues(robot: Robot, stops: Sequence[StopRecord], profile: SpeedProfile, start_x_m: float,
                  crawl_m: float | None = None, clock: bool = False,
                  defer: Sequence[tuple[float, tuple[int, ...], float]] | None = None) -> list[list[tuple[int, int, float, float]]]:
    """Per group, the stops' picks in order as ``(fruit id, global arm id, leave_s, not_before_s)``.

    ``leave_s`` is just after that stop's creep ends; ``not_before_s`` is ``-inf``, or with ``clock``
    the stop's arrival (``crawl_m`` before the stop, within microseconds of the creep's start) plus the
    time the pick was decided standing still (:attr:`StopRecord.pick_decided_s`): the window
    plan's own clock. ``defer`` (per stop, with ``clock``): ``(time_s, pick indices, crawl_m)``: those
    picks come after the group's other picks of the stop, not before ``time_s`` from the arrival, and
    that stop's creep is ``crawl_m`` (rows/clocked_replay.py). ``crawl_m`` defaults to :data:`CRAWL_M`,
    with ``clock`` and no ``defer`` to :data:`CLOCK_CRAWL_M`.
    """
    crawl_m = (CLOCK_CRAWL_M if clock else CRAWL_M) if crawl_m is None else crawl_m
    queues: list[list[tuple[int, int, float, float]]] = [[] for _ in range(robot.num_groups)]
    for k, s in enumerate(stops):
        decided = s.pick_decided_s if clock and len(s.pick_decided_s) == len(s.picks) else None
        later_s, later, c_m = defer[k] if decided is not None and defer is not None else (np.inf, (), crawl_m)
        leave_s = float(profile.time_at_s(s.platform_x_m - start_x_m + c_m))
        arrive_s = float(profile.time_at_s(max(s.platform_x_m - start_x_m - c_m, 0.0)))
        tail: list[tuple[int, tuple[int, int, float, float]]] = []
        for j, (f, a) in enumerate(s.picks):
            g = int(robot.arm_group[a])
            if j in later:
                tail.append((g, (f, a, leave_s, arrive_s + later_s)))
                continue
            queues[g].append((f, a, leave_s, arrive_s + decided[j] if decided is not None else -np.inf))
        for g, entry in tail:
            queues[g].append(entry)
    return queues


def drive_replay(sim: Simulator, queues: Sequence[Sequence[tuple[int, int, float, float]]]) -> None:
    """Run ``sim`` to the end by the execution rule of the module docstring.

    An entry is not decided before its ``not_before_s`` (the group waits until then,
    :meth:`Simulator.wait_until`).
    """
    ptr = [0] * len(queues)
    n_arms = sim.num_arms
    while not sim.done:
        g = sim.deciding_group
        q, i, now = queues[g], ptr[g], sim.now_s
        lo = sim.group_arms(g).start
        mask = sim.available_mask(g)
        status = sim.status
        chosen, wait_s = None, None
        while i < len(q):
            f, a, leave_s, not_before_s = q[i]
            if now < not_before_s - EPS_S:
                wait_s = not_before_s
                break
            if mask[f, a - lo]:
                chosen = (f, a - lo)
                i += 1
                break
            if is_finished(status[f:f + 1], n_arms)[0] or now > leave_s + EPS_S:
                i += 1
                continue
            break
        ptr[g] = i
        if wait_s is not None:
            sim.wait_until(wait_s)
        elif chosen is not None:
            if sim.decide(*chosen).passed and not sim.done:
                sim.yield_turn()
        elif i >= len(q):
            sim.finish_group()
        else:
            sim.yield_turn()
