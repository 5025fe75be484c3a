"""Named accessors of the kernel state (re-exported by :mod:`harvestplan.sim.state`).

Scalar accessors (``arm_x(s, a)``...) are inlined into compiled callers; vector accessors return
views (read them once, before a loop); the ``*_of`` forms take one field, for kernels that are
handed single fields (numba's dispatch from Python costs about 0.3 us per array argument).
"""

from __future__ import annotations

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.sim.layout import (
    AF_AVAIL,
    AF_X,
    FI_ATTEMPTS,
    FI_INFLIGHT,
    FI_STATUS,
    GF_FREE,
    GF_HELD,
    GF_Z,
    GI_DONE,
    GI_FRUIT,
    MI_MAKESPAN,
    MI_STEPS,
    RP_ARM_X0,
    RP_AX,
    RP_AY,
    RP_AZ,
    RP_TGRASP,
    RP_TPLACE,
    RP_VPLAT,
    RP_VX,
    RP_VY,
    RP_VZ,
    KernelState,
)
from harvestplan.util.jit import njit, register_jitable


# ----- sizes ------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def num_arms(s: KernelState) -> int:
    """Arms ``A`` of the robot."""
    return s.reach.shape[1]


@njit(cache=True, inline="always")
def num_groups(s: KernelState) -> int:
    """Groups ``G`` of the robot."""
    return s.grp_f.shape[0]


@njit(cache=True, inline="always")
def num_fruits(s: KernelState) -> int:
    """Fruits ``n`` of the scene."""
    return s.fruit_i.shape[0]


# ----- robot parameters ---------------------------------------------------------------------------
@njit(cache=True, inline="always")
def speeds_mps(rp: np.ndarray) -> tuple[float, float, float]:
    """Maximum speeds ``(v_x, v_y, v_z)`` of a robot parameter vector."""
    return rp[RP_VX], rp[RP_VY], rp[RP_VZ]


@njit(cache=True, inline="always")
def accels_mps2(rp: np.ndarray) -> tuple[float, float, float]:
    """Maximum accelerations ``(a_x, a_y, a_z)`` of a robot parameter vector."""
    return rp[RP_AX], rp[RP_AY], rp[RP_AZ]


@njit(cache=True, inline="always")
def grasp_place_s(rp: np.ndarray) -> tuple[float, float]:
    """``(t_grasp, t_place)`` of a robot parameter vector."""
    return rp[RP_TGRASP], rp[RP_TPLACE]


# ----- scalar accessors (Python and compiled code, outside hot loops) -----------------------------------------------
@njit(cache=True, inline="always")
def arm_x(s: KernelState, a: int) -> float:
    """Resting x of arm ``a`` after all committed motion (m)."""
    return s.arm_f[a, AF_X]


@njit(cache=True, inline="always")
def arm_avail_s(s: KernelState, a: int) -> float:
    """Time from which arm ``a`` may start a new approach (s)."""
    return s.arm_f[a, AF_AVAIL]


@njit(cache=True, inline="always")
def beam_z(s: KernelState, g: int) -> float:
    """Resting height of group ``g``'s beam after all committed motion (m)."""
    return s.grp_f[g, GF_Z]


@njit(cache=True, inline="always")
def group_free_s(s: KernelState, g: int) -> float:
    """Time group ``g`` next becomes free to decide (s)."""
    return s.grp_f[g, GF_FREE]


@njit(cache=True, inline="always")
def group_held_s(s: KernelState, g: int) -> float:
    """End of the grasp that holds group ``g``'s beam (s)."""
    return s.grp_f[g, GF_HELD]


@njit(cache=True, inline="always")
def group_finished(s: KernelState, g: int) -> bool:
    """Group ``g`` takes no further assignment."""
    return s.grp_i[g, GI_DONE] == 1


@njit(cache=True, inline="always")
def fruit_status(s: KernelState, f: int) -> int:
    """Status code of fruit ``f`` (see the module docstring)."""
    return s.fruit_i[f, FI_STATUS]


@njit(cache=True, inline="always")
def fruit_in_flight(s: KernelState, f: int) -> bool:
    """An attempt on fruit ``f`` is under way (outcome not yet known)."""
    return s.fruit_i[f, FI_INFLIGHT] == 1


@njit(cache=True, inline="always")
def set_fruit_in_flight(s: KernelState, f: int, flag: int) -> None:
    """Set fruit ``f``'s in-flight flag (trial commits undo the flag they set)."""
    s.fruit_i[f, FI_INFLIGHT] = flag


@njit(cache=True, inline="always")
def finish_group(s: KernelState, g: int) -> None:
    """Group ``g`` takes no further assignment."""
    s.grp_i[g, GI_DONE] = 1


@njit(cache=True, inline="always")
def forget_attempt(s: KernelState, g: int) -> None:
    """Group ``g`` no longer waits for the outcome of its attempt (a lookahead assumes it known)."""
    s.grp_i[g, GI_FRUIT] = -1


@njit(cache=True, inline="always")
def steps(s: KernelState) -> int:
    """Decision steps so far, passes included."""
    return int(s.misc[MI_STEPS])


@njit(cache=True, inline="always")
def makespan_s(s: KernelState) -> float:
    """End of the last placement or motion scheduled so far (s)."""
    return s.misc[MI_MAKESPAN]


# ----- vector accessors (views; Python and compiled code) -----------------------------------------
@register_jitable
def arm_xs(s: KernelState) -> np.ndarray:
    """Resting x of every arm ``[A]`` (a view). Read views like this once, before a loop."""
    return arm_xs_of(s.arm_f)


@register_jitable
def arm_xs_of(arm_f: np.ndarray) -> np.ndarray:
    """:func:`arm_xs` from the state's ``arm_f`` field (for kernels handed single fields)."""
    return arm_f[:, AF_X]


@register_jitable
def arm_avails_s(s: KernelState) -> np.ndarray:
    """Time each arm may start a new approach ``[A]`` (a view)."""
    return arm_avails_of(s.arm_f)


@register_jitable
def arm_avails_of(arm_f: np.ndarray) -> np.ndarray:
    """:func:`arm_avails_s` from the state's ``arm_f`` field."""
    return arm_f[:, AF_AVAIL]


@register_jitable
def beam_zs(s: KernelState) -> np.ndarray:
    """Resting height of every beam ``[G]`` (a view)."""
    return beam_zs_of(s.grp_f)


@register_jitable
def beam_zs_of(grp_f: np.ndarray) -> np.ndarray:
    """:func:`beam_zs` from the state's ``grp_f`` field."""
    return grp_f[:, GF_Z]


@register_jitable
def group_helds_s(s: KernelState) -> np.ndarray:
    """End of the grasp holding each beam ``[G]`` (a view)."""
    return s.grp_f[:, GF_HELD]


@register_jitable
def statuses(s: KernelState) -> np.ndarray:
    """Status code of every fruit ``[n]`` (a view)."""
    return statuses_of(s.fruit_i)


@register_jitable
def statuses_of(fruit_i: np.ndarray) -> np.ndarray:
    """:func:`statuses` from the state's ``fruit_i`` field."""
    return fruit_i[:, FI_STATUS]


@register_jitable
def attempts_made(s: KernelState) -> np.ndarray:
    """Finished attempts of every fruit ``[n]`` (a view)."""
    return s.fruit_i[:, FI_ATTEMPTS]


@register_jitable
def in_flight(s: KernelState) -> np.ndarray:
    """Fruits being attempted right now ``[n]`` bool (a new array)."""
    return s.fruit_i[:, FI_INFLIGHT] == 1


@register_jitable
def group_frees_s(s: KernelState) -> np.ndarray:
    """Time each group next becomes free to decide ``[G]`` (a view)."""
    return group_frees_of(s.grp_f)


@register_jitable
def group_frees_of(grp_f: np.ndarray) -> np.ndarray:
    """:func:`group_frees_s` from the state's ``grp_f`` field."""
    return grp_f[:, GF_FREE]


@register_jitable
def group_finished_flags(s: KernelState) -> np.ndarray:
    """Finished flag (1) of every group ``[G]`` (a view)."""
    return s.grp_i[:, GI_DONE]


@register_jitable
def in_flight_flags(s: KernelState) -> np.ndarray:
    """In-flight flag (1) of every fruit ``[n]`` (a view)."""
    return in_flight_flags_of(s.fruit_i)


@register_jitable
def in_flight_flags_of(fruit_i: np.ndarray) -> np.ndarray:
    """:func:`in_flight_flags` from the state's ``fruit_i`` field."""
    return fruit_i[:, FI_INFLIGHT]


@njit(cache=True)
def track_until_s(s: KernelState, f: int, a: int) -> float:
    """Continuous platform motion: the last time arm ``a`` can start tracking fruit ``f``.

    A fruit at platform-frame x ``X - v t`` can be tracked by arm ``a`` until
    ``(X - x_min(a)) / v - (t_ext + t_grasp)`` (docs/model.md sec. 9).
    """
    rp = s.rp
    t_ext = axis_time(s.pos[f, 1], rp[RP_VY], rp[RP_AY])
    return (s.pos[f, 0] - rp[RP_ARM_X0 + 2 * a]) / rp[RP_VPLAT] - (t_ext + rp[RP_TGRASP])
