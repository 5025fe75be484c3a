"""Choosing the advance rule: the most fruit per second at a target share of fruit picked.

The planner tries candidate rules on its own model of the row (the public row: observed
positions, one attempt each) over a prefix of it, each run by the one simulator through
:func:`harvestplan.rows.windows.run_stop_and_go`, and keeps the fastest rule whose share of
reachable fruit picked meets the target (the highest share when none does). Candidates: the
step between stops (whole windows, or half windows so that leftovers are offered again) and a
dwell cap at a few fractions of the uncapped median dwell (plus no cap).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.planners.base import Planner
from harvestplan.robot.description import Robot
from harvestplan.rows.result import RowResult
from harvestplan.rows.windows import AdvanceRule, run_stop_and_go, window_m
from harvestplan.scene.row import Row

STEP_FRACTIONS = (1.0, 0.5)
CAP_FRACTIONS = (0.6, 0.8, 0.9)


@dataclass(frozen=True)
class Candidate:
    """One rule tried on the tuning segment, with what it achieved there."""

    rule: AdvanceRule
    fruit_per_s: float
    share_of_reachable: float


@dataclass(frozen=True)
class Tuning:
    """The chosen rule and every candidate tried (in the order tried)."""

    rule: AdvanceRule
    target_share: float
    segment_m: float
    candidates: tuple[Candidate, ...]


def row_prefix(row: Row, length_m: float) -> Row:
    """The first ``length_m`` of ``row`` (the whole row when it is shorter)."""
    if length_m >= row.length_m:
        return row
    keep = np.flatnonzero(row.scene.positions_m[:, 0] <= length_m)
    sc = row.scene
    scene = sc.with_(positions_m=sc.positions_m[keep], attempts_needed=sc.attempts_needed[keep],
                     drop_attempt=sc.drop_attempt[keep], appear_time_s=sc.appear_time_s[keep],
                     observed_m=sc.observed_m[keep])
    return Row(scene, float(length_m), row.tree_x_m[row.tree_x_m <= length_m], f"{row.name}[:{length_m:g}m]")


def _pick(cands: Sequence[Candidate], target: float) -> AdvanceRule:
    ok = [c for c in cands if c.share_of_reachable >= target - 1e-12]
    if ok:
        return max(ok, key=lambda c: c.fruit_per_s).rule
    return max(cands, key=lambda c: (c.share_of_reachable, c.fruit_per_s)).rule


def choose_rule(robot: Robot, row: Row, planner: Planner, *, target_share: float = 0.9, segment_m: float | None = None,
                seed: int = 0, time_budget_s: float | None = None, step_fractions: Sequence[float] = STEP_FRACTIONS,
                cap_fractions: Sequence[float] = CAP_FRACTIONS) -> Tuning:
    """Pick the advance rule for ``row`` (see the module docstring).

    Args:
        robot: The design.
        row: The row as the planner knows it (pass ``row.public()``).
        planner: Plans every window.
        target_share: Share of reachable fruit that must be picked (0 < s <= 1).
        segment_m: Length of the prefix tried (default: four windows, at least 6 m).
        seed: Seed of the planner runs.
        time_budget_s: Per-window budget of anytime planners.
        step_fractions: Steps tried, as shares of the window.
        cap_fractions: Dwell caps tried, as shares of the uncapped median dwell.
    """
    if not 0.0 < target_share <= 1.0:
        raise HarvestPlanError(f"target share must be in (0, 1], got {target_share}")
    x_lo, x_hi = window_m(robot)
    seg = row_prefix(row, segment_m if segment_m is not None else max(6.0, 4 * (x_hi - x_lo)))
    cands: list[Candidate] = []

    def trial(rule: AdvanceRule) -> RowResult:
        r = run_stop_and_go(robot, seg, planner, rule, seed=seed, time_budget_s=time_budget_s)
        cands.append(Candidate(rule, r.fruit_per_s, r.share_of_reachable))
        return r

    for frac in step_fractions:
        free = trial(AdvanceRule(frac, math.inf))
        dwell = [s.dwell_s for s in free.stops if s.dwell_s > 0]
        if not dwell:
            continue
        median = float(np.median(dwell))
        for q in cap_fractions:
            trial(AdvanceRule(frac, q * median))
    if not cands:
        return Tuning(AdvanceRule(), target_share, seg.length_m, ())
    return Tuning(_pick(cands, target_share), target_share, seg.length_m, tuple(cands))


SPEED_STEP = 1.04  # continuous: neighbouring candidate speeds differ by 4 %
CURVE_SHARES = (0.85, 0.99)  # the walk goes down to this share and up to this one (or MAX_WALK steps)
MAX_WALK = 6
MAX_STEPS = 25  # and never more than this many steps from the first guess
LEAD_FRACTION = 0.5  # continuous: half the window over the row at time 0


@dataclass(frozen=True)
class SpeedCandidate:
    """One platform speed tried on the planner's model of the row, with what it achieved there."""

    speed_mps: float
    fruit_per_s: float
    share_of_reachable: float
    slowest_mps: float = -1.0  # a profile's slowest segment (-1: the speed itself); the walk stops at the cap
    scale: float = 1.0  # a profile's pace scale (larger: faster)
    family: str = "speed"  # one speed, or a profile family of rows/profiles.py ("pace", "dwell", "release")
    crawl_fraction: float = -1.0  # a dwell profile's creep over each stop's step (-1: not a dwell profile)

    def __post_init__(self) -> None:
        if self.slowest_mps < 0:
            object.__setattr__(self, "slowest_mps", self.speed_mps)


@dataclass(frozen=True)
class SpeedTuning:
    """The chosen continuous speed and every candidate tried (ascending speed)."""

    speed_mps: float
    lead_m: float
    target_share: float
    segment_m: float
    candidates: tuple[SpeedCandidate, ...]


def _first_guess_mps(robot: Robot, row: Row, planner: Planner, seed: int) -> float:
    """The speed at which fruit enters the window as fast as the robot picks the row's first window standing still."""
    x_lo, x_hi = window_m(robot)
    first = run_stop_and_go(robot, row_prefix(row, x_hi - x_lo), planner, AdvanceRule(), seed=seed)
    density = max(first.reachable, 1) / min(row.length_m, x_hi - x_lo)
    return max(first.fruit_per_s, 1e-3) / density


def choose_speed(robot: Robot, row: Row, planner: Planner, *, target_share: float = 0.9,
                 segment_m: float | None = None, seed: int = 0, lead_fraction: float = LEAD_FRACTION) -> SpeedTuning:
    """Pick the continuous platform speed for ``row``: the most fruit/s at ``target_share``.

    Candidates lie on a geometric grid (:data:`SPEED_STEP`) through a first guess (the speed
    at which fruit enters the window as fast as the robot picks the first window standing
    still); each is one continuous run of the planner's model of the row (the whole public
    row by default: one simulator pass, cheap next to stop-and-go's planning of every
    window). The walk goes to faster speeds until the share falls below
    ``CURVE_SHARES[0]`` and to slower ones until it reaches ``CURVE_SHARES[1]`` (the target
    included), at most :data:`MAX_WALK` steps each way beyond the target, so the candidates
    are also the design's fruit/s-against-share curve. The platform starts with
    ``lead_fraction`` of the window over the row.
    """
    from harvestplan.rows.continuous import run_continuous

    seg, lead_m, cap = _speed_setup(robot, row, target_share, segment_m, lead_fraction)
    guess = min(cap, _first_guess_mps(robot, seg, planner, seed))

    def trial(k: int) -> SpeedCandidate:
        v = min(cap, guess * SPEED_STEP**k)
        r = run_continuous(robot, seg, planner, v, seed=seed, lead_m=lead_m)
        return SpeedCandidate(v, r.fruit_per_s, r.share_of_reachable)

    cands = _walk(trial, target_share, cap)
    return SpeedTuning(best_speed(cands, target_share), lead_m, target_share, seg.length_m, tuple(cands))


def _speed_setup(robot: Robot, row: Row, target_share: float, segment_m: float | None,
                 lead_fraction: float) -> tuple[Row, float, float]:
    """The tuning row, the lead-in and the speed cap of a continuous tuning (arguments checked)."""
    if not 0.0 < target_share <= 1.0:
        raise HarvestPlanError(f"target share must be in (0, 1], got {target_share}")
    if not 0.0 <= lead_fraction <= 1.0:
        raise HarvestPlanError(f"lead_fraction must be in [0, 1], got {lead_fraction}")
    x_lo, x_hi = window_m(robot)
    seg = row if segment_m is None else row_prefix(row, segment_m)
    cap = min(0.95 * robot.axis_x.v_max_mps, robot.platform_or_default.v_max_mps)
    return seg, lead_fraction * (x_hi - x_lo), cap


def _walk(trial: Callable[[int], SpeedCandidate], target_share: float, cap: float,
          shares: tuple[float, float] = CURVE_SHARES, max_walk: int = MAX_WALK) -> list[SpeedCandidate]:
    """Walk grid steps ``k`` (faster for larger k) from 0 as :func:`choose_speed` says; candidates by ascending speed.

    Faster until the share falls below ``min(shares[0], target)`` and slower until it reaches
    ``max(shares[1], target)``, at most ``max_walk`` steps beyond the target each way
    (``shares == (target, target)``: the two candidates that bracket the target).
    """
    tried: dict[int, SpeedCandidate] = {}

    def at(k: int) -> SpeedCandidate:
        if k not in tried:
            tried[k] = trial(k)
        return tried[k]

    lo_share, hi_share = min(shares[0], target_share), max(shares[1], target_share)
    k, walked = 0, 0
    while at(k).share_of_reachable >= lo_share and walked < max_walk and tried[k].slowest_mps < cap and k < MAX_STEPS:
        k += 1
        walked += 1 if tried[k - 1].share_of_reachable < target_share else 0
    k, walked = 0, 0
    while at(k).share_of_reachable < hi_share and walked < max_walk and k > -MAX_STEPS:
        k -= 1
        walked += 1 if tried[k + 1].share_of_reachable >= target_share else 0
    return [tried[k] for k in sorted(tried)]


def _best(cands: Sequence[SpeedCandidate], target_share: float) -> SpeedCandidate:
    ok = [c for c in cands if c.share_of_reachable >= target_share - 1e-12]
    return max(ok, key=lambda c: c.fruit_per_s) if ok else max(cands, key=lambda c: (c.share_of_reachable, c.fruit_per_s))


def best_speed(cands: Sequence[SpeedCandidate], target_share: float) -> float:
    """The speed of the most fruit/s among candidates meeting ``target_share`` (the highest share when none does)."""
    return _best(cands, target_share).speed_mps
