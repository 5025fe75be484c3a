"""Choosing a platform speed that varies along the row (continuous motion), on the planner's model of the row.

A :class:`~harvestplan.sim.platform_profile.SpeedProfile` is a plan variable: the speed per
stretch of row (as Zhu and Vougioukas, arXiv 2505.10028, treat the vehicle speed). Every
candidate is one run of the planner's model of the row in the one simulator
(:func:`harvestplan.rows.continuous.run_continuous`); two families are tried:

* **pace** (session 4): the pace (seconds per metre of travel) follows the time each window of
  the model took to clear standing still (one uncapped stop-and-go pass, :func:`work_profile`),
  interpolated between windows and changed every quarter window (:func:`pace_profile`); one
  scale on that pace is walked.
* **dwell** (session 5): the platform follows the plan stop-and-go's own chooser makes for the
  model (:func:`harvestplan.rows.tuning.choose_rule`, then that rule over the model row): at
  each of its stops it creeps over ``crawl_fraction`` of the step (at least a millimetre) in
  that stop's dwell divided by the scale, and drives at the speed cap between stops
  (:func:`dwell_profile`). At scale 1 and no creep this is stop-and-go's own schedule, driven
  without stopping: the arms work each window as they would standing there, and they may also
  pick while the platform creeps and place while it drives on. A scale above 1 shortens every
  dwell; creeping brings the next window's fruit in while the arms finish the last picks.

* **release** (session 6): stop-and-go's plan replayed (rows/replay.py): the platform creeps a
  micrometre at each of its stops and leaves when the window's last grasp ended standing still,
  and the arms follow stop-and-go's window plans in the one simulator instead of deciding online;
  retraction and placement overlap the drive on. Where a run loses fruit of a stop's plan, that
  stop is held a few seconds longer in the next round (:func:`_release_rounds`).
* **clocked** (session 7, rows/clocked_replay.py): the release profile on stop-and-go's own clock: no
  pick is decided before stop-and-go decided it, counted from the stop's arrival, so every
  window runs as it ran standing still, and the hold creeps into or past each stop so that no
  planned fruit sits on its arm's reach limit. It starts as stop-and-go does, with the window over
  the row's first window (``lead_m``: the window's length less the creep).

The **share floor** is the share of reachable fruit stop-and-go's plan reaches on the model;
the chosen profile is the fastest candidate whose share reaches ``max(target, floor)`` (the
highest share when none does), so continuous motion is planned for at least the share
stop-and-go picks. Every family walks the scale only until the needed share is bracketed.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner
from harvestplan.robot.description import Robot
from harvestplan.rows.clocked_replay import clocked_lead_m, clocked_rounds, hold_switch_s
from harvestplan.rows.replay import CRAWL_M, EXTEND_ROUNDS, EXTEND_S, creep_after, lost_per_stop, release_profile
from harvestplan.rows.result import RowResult, StopRecord
from harvestplan.rows.tuning import LEAD_FRACTION, SPEED_STEP, SpeedCandidate, _best, _speed_setup, _walk, choose_rule
from harvestplan.rows.windows import AdvanceRule, run_stop_and_go, window_m
from harvestplan.scene.row import Row
from harvestplan.sim.platform_profile import SpeedProfile

PACE_STEP_FRACTION = 0.25  # a pace profile changes speed every quarter window of travel
DWELL_STEP = 1.02  # dwell profiles: neighbouring scales differ by 2 %
CRAWL_FRACTIONS = (0.0, 0.5)  # dwell profiles: creep over none (1 mm) or half of each stop's step
CRAWL_MIN_M = 1e-3
FAMILIES = ("pace", "dwell", "release", "clocked")
REFINE = 2  # halvings of the bracket around the needed share, per family


@dataclass(frozen=True)
class ProfileTuning:
    """The chosen speed profile and every candidate tried (``speed_mps``: a run's mean speed).

    Attributes:
        profile: The chosen profile.
        scale: Its scale (larger: faster); ``family`` and ``crawl_fraction`` say which kind.
        lead_m: Row inside the window at time 0.
        target_share: The target share of reachable fruit.
        floor_share: The share stop-and-go's plan reaches on the model (0 when not matched).
        segment_m: Length of the model row the candidates ran.
        candidates: Every candidate (per family and creep, by ascending scale).
        family: ``pace``, ``dwell`` or ``release``.
        crawl_fraction: A dwell profile's creep (-1 for a pace profile, 0 for release).
        result: The chosen candidate's run on the model (the run of the row itself when the
            model is the row).
        replay: A release or clocked profile's stops, whose window plans the arms follow
            (``run_continuous(..., replay=...)``); None for the other families.
        replay_clock: Whether the replay keeps the plans' clock (the clocked family).
        replay_defer: The clocked replay's deferred picks per stop (rows/clocked_replay.py::hold_switch_s).
    """

    profile: SpeedProfile
    scale: float
    lead_m: float
    target_share: float
    floor_share: float
    segment_m: float
    candidates: tuple[SpeedCandidate, ...]
    family: str
    crawl_fraction: float
    result: RowResult
    replay: tuple[StopRecord, ...] | None = None
    replay_clock: bool = False
    replay_defer: tuple[tuple[float, tuple[int, ...], float], ...] | None = None


def work_profile(robot: Robot, row: Row, planner: Planner, seed: int = 0,
                 uncapped: RowResult | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The row's work along it: ``(platform_x_m [S], pace_s_per_m [S])`` at each stop of an uncapped stop-and-go run.

    Every window of the planner's model of the row is planned and run standing still
    (:func:`run_stop_and_go`, whole windows, no dwell cap; or ``uncapped``, that run done
    already); a window that took ``T`` seconds to clear asks for a pace of ``T / W`` seconds
    per metre of platform travel (``W`` the window's length): the time the robot needs for that
    stretch of row, clumps and their heights included.
    """
    x_lo, x_hi = window_m(robot)
    sg = uncapped if uncapped is not None else run_stop_and_go(robot, row, planner, AdvanceRule(), seed=seed)
    x = np.array([s.platform_x_m for s in sg.stops])
    pace = np.array([s.dwell_s for s in sg.stops]) / (x_hi - x_lo)
    return x, pace


def pace_profile(robot: Robot, stops_x_m: np.ndarray, pace_s_per_m: np.ndarray, scale: float, start_x_m: float,
                 length_m: float, cap_mps: float) -> SpeedProfile:
    """The speed profile that drives at ``pace / scale`` (interpolated between stops) from ``start_x_m`` over ``length_m``.

    Segments are :data:`PACE_STEP_FRACTION` of a window long; a stretch with no work (pace 0)
    and every segment faster than ``cap_mps`` drives at ``cap_mps``; the last speed holds
    beyond ``length_m``.
    """
    x_lo, x_hi = window_m(robot)
    step = PACE_STEP_FRACTION * (x_hi - x_lo)
    edges = np.arange(0.0, length_m + step, step)
    mid = start_x_m + 0.5 * (edges[:-1] + edges[1:])
    if stops_x_m.size:
        pace = np.interp(mid, stops_x_m, pace_s_per_m) / scale
    else:
        pace = np.zeros(mid.size)
    speed = np.where(pace > 0, 1.0 / np.maximum(pace, 1e-12), cap_mps)
    return SpeedProfile.from_pace(edges, np.minimum(speed, cap_mps))


def dwell_profile(stops: Sequence[StopRecord], scale: float, crawl_m: float, start_x_m: float, length_m: float,
                  cap_mps: float) -> SpeedProfile:
    """Stop-and-go's ``stops`` driven without stopping: creep ``crawl_m`` at each stop in its dwell / ``scale``.

    From ``start_x_m`` the platform drives at ``cap_mps`` to each stop's position, creeps
    ``crawl_m`` there at ``crawl_m * scale / dwell_s`` (at most ``cap_mps``), and drives on;
    after the last stop at ``cap_mps`` to ``length_m`` of travel (and beyond).
    """
    edges, speeds = [0.0], []
    for s in stops:
        a = s.platform_x_m - start_x_m
        if a > edges[-1] + 1e-9:
            edges.append(a)
            speeds.append(cap_mps)
        edges.append(max(a, edges[-1]) + crawl_m)
        speeds.append(min(cap_mps, crawl_m * scale / s.dwell_s) if s.dwell_s > 0 else cap_mps)
    if length_m > edges[-1] + 1e-9 or not speeds:
        edges.append(max(length_m, edges[-1] + crawl_m))
        speeds.append(cap_mps)
    return SpeedProfile.from_pace(np.array(edges), np.array(speeds))


def _dwell_at(stops: Sequence[StopRecord], k: float, *, crawl: float, p0: float, travel_m: float,
              cap: float) -> SpeedProfile:
    """The dwell family's profile at grid point ``k`` (scale ``DWELL_STEP**k``)."""
    return dwell_profile(stops, DWELL_STEP**k, crawl, p0, travel_m, cap)


def _family_walk(make: Callable[[float], SpeedProfile], run: Callable[[SpeedProfile], RowResult], step: float,
                 need: float, cap: float, family: str, crawl: float,
                 store: dict[tuple[str, float, float], tuple[SpeedProfile, RowResult]], k0: int = 0) -> list[SpeedCandidate]:
    """Walk one family's scale on the grid ``step**k`` from ``k0`` until ``need`` is bracketed (tuning.py::_walk),
    then halve the bracket :data:`REFINE` times (the fastest scale meeting ``need`` to ``step**(1/2**REFINE)``)."""
    tried: dict[float, SpeedCandidate] = {}

    def trial(j: float) -> SpeedCandidate:
        k = j + k0
        prof = make(k)
        r = run(prof)
        store[(family, crawl, step**k)] = (prof, r)
        tried[j] = SpeedCandidate(r.rule["speed_mps"], r.fruit_per_s, r.share_of_reachable, min(prof.speeds_mps),
                                  step**k, family, crawl)
        return tried[j]

    _walk(trial, need, cap, shares=(need, need), max_walk=1)
    for _ in range(REFINE):
        ok = [k for k, c in tried.items() if c.share_of_reachable >= need - 1e-12]
        short = [k for k, c in tried.items() if c.share_of_reachable < need - 1e-12 and (not ok or k > max(ok))]
        if not ok or not short:
            break
        trial(0.5 * (max(ok) + min(short)))
    return [tried[k] for k in sorted(tried)]


def _release_rounds(robot: Robot, seg: Row, sg: RowResult, need: float,
                    store: dict[tuple[str, float, float], tuple[SpeedProfile, RowResult]],
                    run: Callable[[SpeedProfile], RowResult], p0: float, travel_m: float, cap: float) -> list[SpeedCandidate]:
    """The release family: stop-and-go's plan left at each last grasp, then up to :data:`EXTEND_ROUNDS` rounds in
    which every stop that lost fruit of its plan stays :data:`EXTEND_S` longer, until the run reaches ``need``.
    A candidate's ``scale`` is the plan's grasp time over the time the stops are held (1 before any extension)."""
    x_m = seg.scene.positions_m[:, 0]
    after = creep_after(sg.stops, x_m, window_m(robot))
    extra = np.zeros(len(sg.stops))
    held = sum(max(st.grasp_end_s, 0.0) for st in sg.stops)
    out: list[SpeedCandidate] = []
    for _ in range(EXTEND_ROUNDS + 1):
        prof = release_profile(sg.stops, 1.0, CRAWL_M, p0, travel_m, cap, after, extra)
        r = run(prof)
        scale = held / max(held + float(extra.sum()), 1e-12)
        store[("release", 0.0, scale)] = (prof, r)
        out.append(SpeedCandidate(r.rule["speed_mps"], r.fruit_per_s, r.share_of_reachable, min(prof.speeds_mps), scale,
                                  "release", 0.0))
        lost = lost_per_stop(sg.stops, x_m, r.picked_x_m)
        if r.share_of_reachable >= need - 1e-12 or not lost.any():
            break
        extra = extra + EXTEND_S * (lost > 0)
    return sorted(out, key=lambda c: c.scale)


def _pace_start(uncapped: RowResult, tried: Sequence[SpeedCandidate], need: float) -> int:
    """The pace walk's first grid step: the scale at which the pace run (about the uncapped pass's time at scale 1)
    takes as long as the fastest candidate tried so far that reaches ``need`` (0 when none does)."""
    ok = [c for c in tried if c.share_of_reachable >= need - 1e-12]
    if not ok or uncapped.total_time_s <= 0:
        return 0
    best = max(ok, key=lambda c: c.fruit_per_s)
    time_s = uncapped.picked / max(best.fruit_per_s, 1e-12) * best.share_of_reachable / max(uncapped.share_of_reachable, 1e-12)
    return int(round(np.log(uncapped.total_time_s / time_s) / np.log(SPEED_STEP)))


def choose_profile(robot: Robot, row: Row, planner: Planner, *, target_share: float = 0.9, seed: int = 0,
                   lead_fraction: float = LEAD_FRACTION, match_stop_and_go: bool = True,
                   families: Sequence[str] = FAMILIES, crawl_fractions: Sequence[float] = CRAWL_FRACTIONS,
                   prior: Sequence[SpeedCandidate] = ()) -> ProfileTuning:
    """Pick a continuous speed that varies along ``row`` (see the module docstring).

    Args:
        robot: The design.
        row: The row as the planner knows it (pass ``row.public()``).
        planner: An online planner (decides every pick).
        target_share: Share of reachable fruit that must be picked.
        seed: Seed of the planner runs.
        lead_fraction: Share of the window over the row at time 0.
        match_stop_and_go: Raise the needed share to what stop-and-go's plan reaches on the model.
        families: Candidate families tried (:data:`FAMILIES`); ``dwell`` and ``release`` need nothing more,
            ``pace`` one uncapped stop-and-go pass of the model (shared with the floor when
            stop-and-go's rule is uncapped).
        crawl_fractions: Creeps tried for the dwell family.
        prior: Candidates of other families already run on this model with these arguments (an
            earlier chooser's, read from a sweep's cache); they compete like the ones run here. When
            one of them is chosen, the tuning's ``profile`` and ``result`` are None (the caller has
            that run).
    """
    from harvestplan.rows.continuous import run_continuous

    seg, lead_m, cap = _speed_setup(robot, row, target_share, None, lead_fraction)
    if not families or any(f not in FAMILIES for f in families):
        raise HarvestPlanError(f"profile families must be some of {list(FAMILIES)}, got {list(families)}")
    x_lo, x_hi = window_m(robot)
    p0 = -x_hi + lead_m  # the platform at time 0 (rows/continuous.py::moving_scene)
    travel_m = seg.length_m + (x_hi - x_lo) + x_hi - lead_m  # until the window has left the row
    sg_rule = choose_rule(robot, seg, planner, target_share=target_share, seed=seed).rule
    sg = (run_stop_and_go(robot, seg, planner, sg_rule, seed=seed)
          if match_stop_and_go or any(f in families for f in ("dwell", "release", "clocked")) else None)
    floor = sg.share_of_reachable if match_stop_and_go and sg is not None else 0.0
    need = max(target_share, floor)
    store: dict[tuple[str, float, float], tuple[SpeedProfile, RowResult]] = {}

    def run(prof: SpeedProfile) -> RowResult:
        return run_continuous(robot, seg, planner, prof, seed=seed, lead_m=lead_m)

    cands: list[SpeedCandidate] = []
    if "dwell" in families:
        assert sg is not None
        step_m = sg_rule.step_fraction * (x_hi - x_lo)
        for f in crawl_fractions:
            crawl = max(CRAWL_MIN_M, f * step_m)
            make = functools.partial(_dwell_at, sg.stops, crawl=crawl, p0=p0, travel_m=travel_m, cap=cap)
            cands += _family_walk(make, run, DWELL_STEP, need, cap, "dwell", float(f), store)
    if "pace" in families:
        uncapped = sg if sg is not None and sg_rule == AdvanceRule() else run_stop_and_go(robot, seg, planner, seed=seed)
        stops_x, pace = work_profile(robot, seg, planner, seed, uncapped)
        k0 = _pace_start(uncapped, cands, need)
        cands += _family_walk(lambda k: pace_profile(robot, stops_x, pace, SPEED_STEP**k, p0, travel_m, cap), run,
                              SPEED_STEP, need, cap, "pace", -1.0, store, k0)
    if "release" in families:  # it picks at most the fruit stop-and-go's plan picks: it aims at that share
        assert sg is not None
        cands += _release_rounds(robot, seg, sg, min(need, sg.share_of_reachable), store,
                                 lambda prof: run_continuous(robot, seg, planner, prof, seed=seed, lead_m=lead_m,
                                                             replay=sg.stops), p0, travel_m, cap)
    if "clocked" in families:
        assert sg is not None
        for c, prof, r in _clocked_family(robot, seg, planner, sg, need, seed, cap):
            store[(c.family, c.crawl_fraction, c.scale)] = (prof, r)
            cands.append(c)
    best = _best([*prior, *cands], need)
    if (best.family, best.crawl_fraction, best.scale) not in store or best not in cands:
        return ProfileTuning(None, best.scale, lead_m, target_share, floor, seg.length_m, (*prior, *cands),  # type: ignore[arg-type]
                             best.family, best.crawl_fraction, None)  # type: ignore[arg-type]
    prof, res = store[(best.family, best.crawl_fraction, best.scale)]
    if best.family == "clocked":
        assert sg is not None
        return ProfileTuning(prof, best.scale, clocked_lead_m(robot), target_share, floor, seg.length_m, (*prior, *cands),
                             best.family, best.crawl_fraction, res, sg.stops, True,
                             tuple(hold_switch_s(robot, sg.stops, seg.scene.positions_m)[1]))
    replay = sg.stops if best.family == "release" and sg is not None else None
    return ProfileTuning(prof, best.scale, lead_m, target_share, floor, seg.length_m, (*prior, *cands), best.family,
                         best.crawl_fraction, res, replay)


def _clocked_family(robot: Robot, seg: Row, planner: Planner, sg: RowResult, need: float, seed: int,
                    cap: float) -> list[tuple[SpeedCandidate, SpeedProfile, RowResult]]:
    """The clocked family (rows/clocked_replay.py): stop-and-go's plan ``sg`` replayed on its clock, with its rounds."""
    from harvestplan.rows.continuous import run_continuous

    lead = clocked_lead_m(robot)
    x_lo, x_hi = window_m(robot)
    p0, travel_m = -x_hi + lead, seg.length_m + (x_hi - x_lo) + x_hi - lead
    return clocked_rounds(robot, sg.stops, seg.scene.positions_m, min(need, sg.share_of_reachable),
                          lambda pr, defer: run_continuous(robot, seg, planner, pr, seed=seed, lead_m=lead, replay=sg.stops,
                                                           replay_clock=True, replay_defer=defer),
                          p0, travel_m, cap)
