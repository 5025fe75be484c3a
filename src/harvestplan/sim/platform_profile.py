"""A platform speed that varies along the row: continuous motion with a piecewise-constant speed.

Under continuous motion (docs/model.md sec. 9) the kernel works in the platform frame, where a
fruit's x at time t is ``X - P(t)``, ``P`` the platform's travel since time 0. With one speed
``v``, ``P(t) = v t`` (:mod:`harvestplan.sim.tracking`). A :class:`SpeedProfile` makes ``P``
piecewise linear: speed ``v_k`` from ``t_k`` on (the planner's decision per stretch of row, as
Zhu and Vougioukas, arXiv 2505.10028, choose the vehicle speed). A speed change is taken as
instantaneous: at the millimetres per second of these rows the platform's 0.5 m/s² changes
speed in milliseconds. An arm tracks its fruit at ``-v(t)`` through the change.

Layout in the kernel's robot parameters ``rp``, after the arms' x ranges (from index
``base = RP_ARM_X0 + 2 * num_arms``): ``K``, then the ``K`` start times, the ``K`` positions
``P(t_k)``, the ``K`` speeds. A vector that ends at ``base`` has one constant speed
``rp[RP_VPLAT]``, and every function here then computes exactly what the constant-speed kernel
did (``v * dt``, ``x / v``): constant-speed runs are unchanged bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvestplan.errors import InvalidDecisionError
from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.state import RP_VPLAT
from harvestplan.util.jit import njit

BISECTIONS = 60


@dataclass(frozen=True)
class SpeedProfile:
    """Platform speed ``speeds_mps[k]`` from ``start_s[k]`` on (``start_s[0] = 0``, increasing; speeds > 0).

    Attributes:
        start_s: Segment start times ``[K]``, seconds.
        speeds_mps: Segment speeds ``[K]``, m/s; the last one holds to the end of the run.
    """

    start_s: tuple[float, ...]
    speeds_mps: tuple[float, ...]

    def __post_init__(self) -> None:
        t, v = np.asarray(self.start_s, float), np.asarray(self.speeds_mps, float)
        if t.ndim != 1 or t.shape != v.shape or t.size == 0:
            raise InvalidDecisionError(f"a speed profile needs as many start times as speeds (at least one), "
                                       f"got {t.size} and {v.size}")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise InvalidDecisionError("a speed profile's start times must begin at 0 and increase strictly")
        if not np.all(v > 0) or not np.all(np.isfinite(v)):
            raise InvalidDecisionError("a speed profile's speeds must be finite and > 0 (a stop is stop-and-go)")

    @classmethod
    def from_pace(cls, edges_m: np.ndarray, speeds_mps: np.ndarray) -> SpeedProfile:
        """The profile that drives ``speeds_mps[k]`` over platform travel ``[edges_m[k], edges_m[k + 1])``."""
        e, v = np.asarray(edges_m, float), np.asarray(speeds_mps, float)
        if e.shape != (v.size + 1,) or e[0] != 0.0:
            raise InvalidDecisionError("from_pace needs K + 1 travel edges from 0 for K speeds")
        t = np.concatenate([[0.0], np.cumsum(np.diff(e) / v)])[:-1]
        return cls(tuple(float(x) for x in t), tuple(float(x) for x in v))

    @property
    def positions_m(self) -> np.ndarray:
        """Platform travel at each segment start ``[K]``."""
        t, v = np.asarray(self.start_s), np.asarray(self.speeds_mps)
        return np.concatenate([[0.0], np.cumsum(np.diff(t) * v[:-1])])

    @property
    def max_speed_mps(self) -> float:
        """The fastest segment."""
        return float(max(self.speeds_mps))

    def params(self) -> list[float]:
        """The kernel's layout (see the module docstring): ``[K, t..., P..., v...]``."""
        return [float(len(self.start_s)), *self.start_s, *self.positions_m.tolist(), *self.speeds_mps]

    def travel_m(self, t_s: np.ndarray | float) -> np.ndarray:
        """``P(t)``, vectorised (the last segment extends beyond its start; segment 0 before 0)."""
        rp = np.array([0.0] * RP_VPLAT + [self.speeds_mps[0]] + self.params())
        return np.vectorize(lambda t: plat_x(rp, RP_VPLAT + 1, float(t)))(t_s)

    def time_at_s(self, travel_m: np.ndarray | float) -> np.ndarray:
        """``P⁻¹(x)``: when the platform has travelled ``x`` (vectorised)."""
        rp = np.array([0.0] * RP_VPLAT + [self.speeds_mps[0]] + self.params())
        return np.vectorize(lambda x: plat_t(rp, RP_VPLAT + 1, float(x)))(travel_m)


@njit(cache=True)
def has_profile(rp: np.ndarray, base: int) -> bool:
    """Whether ``rp`` carries a speed profile after index ``base`` (else one speed, ``rp[RP_VPLAT]``)."""
    return rp.shape[0] > base


@njit(cache=True)
def _segment(rp: np.ndarray, base: int, value: float, col: int) -> int:
    """The last segment whose column ``col`` (0 start times, 1 positions) is <= ``value`` (0 if none)."""
    k = int(rp[base])
    first = base + 1 + col * k
    lo, hi = 0, k - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if rp[first + mid] <= value:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True)
def plat_x(rp: np.ndarray, base: int, t: float) -> float:
    """Platform travel ``P(t)`` (one speed: ``v t``)."""
    if not has_profile(rp, base):
        return rp[RP_VPLAT] * t
    k = int(rp[base])
    i = _segment(rp, base, t, 0)
    return rp[base + 1 + k + i] + rp[base + 1 + 2 * k + i] * (t - rp[base + 1 + i])


@njit(cache=True)
def plat_t(rp: np.ndarray, base: int, x: float) -> float:
    """The time at which the platform has travelled ``x`` (one speed: ``x / v``)."""
    if not has_profile(rp, base):
        return x / rp[RP_VPLAT]
    k = int(rp[base])
    i = _segment(rp, base, x, 1)
    return rp[base + 1 + i] + (x - rp[base + 1 + k + i]) / rp[base + 1 + 2 * k + i]


@njit(cache=True)
def plat_dx(rp: np.ndarray, base: int, t0: float, dt: float) -> float:
    """Travel from ``t0`` to ``t0 + dt`` (one speed: ``v dt``; within one segment ``v_k dt``, without cancellation)."""
    if not has_profile(rp, base):
        return rp[RP_VPLAT] * dt
    k = int(rp[base])
    i, j = _segment(rp, base, t0, 0), _segment(rp, base, t0 + dt, 0)
    if i == j:
        return rp[base + 1 + 2 * k + i] * dt
    return plat_x(rp, base, t0 + dt) - plat_x(rp, base, t0)


@njit(cache=True)
def plat_dt(rp: np.ndarray, base: int, t0: float, dx: float) -> float:
    """Time from ``t0`` until the platform has travelled ``dx`` more (within one segment ``dx / v_k``)."""
    if not has_profile(rp, base):
        return dx / rp[RP_VPLAT]
    k = int(rp[base])
    i = _segment(rp, base, t0, 0)
    dt = dx / rp[base + 1 + 2 * k + i]
    if _segment(rp, base, t0 + dt, 0) == i:
        return dt
    return plat_t(rp, base, plat_x(rp, base, t0) + dx) - t0


@njit(cache=True)
def plat_v_max(rp: np.ndarray, base: int) -> float:
    """The fastest speed of the profile (one speed: ``v``)."""
    if not has_profile(rp, base):
        return rp[RP_VPLAT]
    k = int(rp[base])
    return rp[base + 1 + 2 * k:base + 1 + 3 * k].max()


@njit(cache=True)
def _slack(rp: np.ndarray, base: int, gap_m: float, t0: float, dur_s: float, vx: float, ax: float) -> float:
    return axis_time(gap_m - plat_dx(rp, base, t0, dur_s), vx, ax) - dur_s


@njit(cache=True)
def intercept_profile_s(rp: np.ndarray, base: int, gap_m: float, t0: float, t_min_s: float, vx: float,
                        ax: float) -> float:
    """:func:`harvestplan.sim.tracking.intercept_s` under a speed profile, for an approach starting at ``t0``.

    The smallest ``T >= t_min_s`` (up to bisection precision, on the feasible side) with
    ``axis_time(|gap - (P(t0 + T) - P(t0))|) <= T``. The bracket for a receding fruit uses the
    profile's top speed, an upper bound on how fast the gap can grow.
    """
    lo = t_min_s
    if _slack(rp, base, gap_m, t0, lo, vx, ax) <= 0.0:
        return lo
    if gap_m - plat_dx(rp, base, t0, lo) > 0.0:
        hi = plat_dt(rp, base, t0, gap_m)  # approaching: until the fruit reaches the arm
        if t0 + hi == t0:  # it gets there within one ulp of the clock: no later time can be told apart
            return max(lo, hi)
    else:
        v = plat_v_max(rp, base)
        e = plat_dx(rp, base, t0, lo) - gap_m
        hi = lo + max(0.0, (vx / ax + e / vx - lo) / (1.0 - v / vx))
    inc = 1e-12 * (1.0 + hi)
    for _ in range(200):  # rounding: the bracket's end missed by an ulp is made feasible, by growing steps
        if _slack(rp, base, gap_m, t0, hi, vx, ax) <= 0.0:
            break
        hi += inc
        inc *= 2.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _slack(rp, base, gap_m, t0, mid, vx, ax) <= 0.0:
            hi = mid
        else:
            lo = mid
    return hi
