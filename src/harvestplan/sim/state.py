"""The simulator's state as one object, with named accessors and the fruit predicates.

Every compiled kernel (the simulator's, the planners', the game's and the learned
features') takes one :class:`KernelState`: a ``NamedTuple`` of arrays, which numba passes as
one argument. Only ``harvestplan.sim`` knows how its arrays are packed; code elsewhere reads
the state through the accessors below (``arm_x``, ``beam_z``, ``fruit_status`` ...) and asks
the predicates (:func:`is_finished`, :func:`is_available`) instead of repeating their rules.

Shapes use ``A`` arms, ``G`` groups, ``n`` fruits. Static fields (the robot and the scene,
never changed by a run):

* ``rp [10]``: robot parameters (speeds, accelerations, safety distances, t_grasp, t_place);
  under continuous platform motion it goes on with the platform speed and each arm's x range
  (``RP_VPLAT``, ``RP_ARM_X0``; docs/model.md sec. 9).
* ``pos [n, 3]``, ``need [n]`` (attempts needed), ``drop [n]`` (attempt that drops the fruit,
  0 for none), ``appear [n]`` (detection time), ``reach [n, A]``.
* ``grp_off [G + 1]`` (first global arm of each group), ``arm_group [A]``.

Dynamic fields (changed by :func:`harvestplan.sim.core.commit` and ``resolve``):

* ``arm_f [A, 4]``: x (resting position after all committed motion), ``move_ok`` (time
  from which the arm is retracted and at rest, so it may be pushed along x), ``avail``
  (time from which it may start a new approach), x at the start of its last motion.
* ``grp_f [G, 8]``: z (resting height), ``held`` (end of the grasp of the group's current
  AEG), ``motion_end`` (end of the beam's last committed motion), ``free`` (time the group
  next becomes free to decide), z at the start of its last motion; then the lowest and
  highest z swept by the beam's earlier pending motions, and the end of those.
* ``grp_i [G, 3]``: fruit in flight (-1 if none), arm of that attempt, finished flag.
* ``fruit_i [n, 3]``: status code, attempts made, in-flight flag.
* ``misc [4]``: makespan, decision steps, commits.

Status codes (the paper's w, generalised to ``A`` arms): ``0`` unvisited, ``1 + arm``
picked, ``1 + A + arm`` failed (still on the tree), ``2A + 1`` invalid (unreachable or
dropped).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from harvestplan.robot.kinematics import axis_time
from harvestplan.util.jit import njit, register_jitable

# robot parameter vector rp
RP_VX, RP_VY, RP_VZ, RP_AX, RP_AY, RP_AZ, RP_DX, RP_DZ, RP_TGRASP, RP_TPLACE = range(10)
# continuous platform motion only (rp longer than 10): platform speed, then each arm's x range
RP_VPLAT, RP_ARM_X0 = 10, 11
# arm_f columns
AF_X, AF_MOVE_OK, AF_AVAIL, AF_X_PREV = range(4)
# grp_f columns
GF_Z, GF_HELD, GF_MOTION_END, GF_FREE, GF_Z_PREV, GF_Z_LO, GF_Z_HI, GF_OLD_END = range(8)
# grp_i columns
GI_FRUIT, GI_ARM, GI_DONE = range(3)
# fruit_i columns
FI_STATUS, FI_ATTEMPTS, FI_INFLIGHT = range(3)
# misc entries
MI_MAKESPAN, MI_STEPS, MI_COMMITS = range(3)

EPS = 1e-9  # time tolerance of every comparison in the simulator (s)


class KernelState(NamedTuple):
    """Static scene and robot arrays plus the dynamic state (see the module docstring)."""

    rp: np.ndarray
    pos: np.ndarray
    need: np.ndarray
    drop: np.ndarray
    appear: np.ndarray
    reach: np.ndarray
    grp_off: np.ndarray
    arm_group: np.ndarray
    arm_f: np.ndarray
    grp_f: np.ndarray
    grp_i: np.ndarray
    fruit_i: np.ndarray
    misc: np.ndarray


def _entry_for(kernel: Callable[..., Any]) -> Callable[..., Any]:
    """A compiled twin of ``kernel(s, *args)`` that takes ``(*s, *args)`` (the state's fields loose)."""

    @njit(cache=True)
    def entry(*args):  # noqa: ANN002, ANN202 - 13 state fields, then the kernel's other arguments
        return kernel(KernelState(*args[:13]), *args[13:])

    return entry


_ENTRIES: dict[Callable[..., Any], Callable[..., Any]] = {}


def call(kernel: Callable[..., Any], s: KernelState, *args: Any) -> Any:  # noqa: ANN401 - whatever the kernel returns
    """``kernel(s, *args)`` from Python, fast.

    numba types a ``NamedTuple`` argument on its slow path (several microseconds a call), but
    loose arrays on its fast one; so Python callers of a kernel in a hot loop go through
    here: the state's fields are passed loose to a compiled twin that rebuilds the state.
    Inside compiled code, call kernels directly.
    """
    entry = _ENTRIES.get(kernel)
    if entry is None:
        entry = _ENTRIES[kernel] = _entry_for(kernel)
    return entry(*s, *args)


def kernel_array(values: np.ndarray, dtype: type) -> np.ndarray:
    """A writeable C-contiguous copy of ``values`` for a state field.

    Scene arrays are read-only; numba types a read-only array on its slow path at every call,
    so the state holds writeable copies (kernels never write the static fields).
    """
    return np.array(values, dtype=dtype, order="C", copy=True)


assert len(KernelState._fields) == 13, "_entry_for slices the first 13 arguments"


def initial_state(rp: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
                  reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, home_x: np.ndarray,
                  home_z: np.ndarray) -> KernelState:
    """The start of a run: arms at ``home_x [A]``, beams at ``home_z [G]``, unreachable fruits invalid."""
    num_arms, num_groups, n = len(home_x), len(home_z), len(pos)
    arm_f = np.zeros((num_arms, 4))
    arm_f[:, AF_X] = home_x
    arm_f[:, AF_X_PREV] = home_x
    grp_f = np.zeros((num_groups, 8))
    for col in (GF_Z, GF_Z_PREV, GF_Z_LO, GF_Z_HI):
        grp_f[:, col] = home_z
    grp_i = np.full((num_groups, 3), -1, dtype=np.int64)
    grp_i[:, GI_DONE] = 0
    fruit_i = np.zeros((n, 3), dtype=np.int64)
    fruit_i[~reach.any(axis=1), FI_STATUS] = invalid_status(num_arms)
    return KernelState(rp, pos, need, drop, appear, reach, grp_off, arm_group, arm_f, grp_f, grp_i, fruit_i,
                       np.zeros(4))


def with_fruit(s: KernelState, pos_m: np.ndarray, need: int, drop: int, appear_s: float,
               reach: np.ndarray) -> KernelState:
    """The state with one more fruit at ``pos_m [3]`` reachable by ``reach [A]`` (new arrays, ``s`` unchanged).

    The fruit is unvisited, or invalid when no arm reaches it.
    """
    row = np.zeros((1, 3), dtype=np.int64)
    row[0, FI_STATUS] = 0 if reach.any() else invalid_status(len(reach))
    return s._replace(
        pos=np.ascontiguousarray(np.concatenate([s.pos, np.asarray(pos_m, np.float64).reshape(1, 3)])),
        need=np.append(s.need, np.int64(need)), drop=np.append(s.drop, np.int64(drop)),
        appear=np.append(s.appear, float(appear_s)),
        reach=np.ascontiguousarray(np.concatenate([s.reach, np.asarray(reach, np.bool_).reshape(1, -1)])),
        fruit_i=np.concatenate([s.fruit_i, row]))


def replace_fields(s: KernelState, **fields: np.ndarray) -> KernelState:
    """The state with some fields replaced (the others shared)."""
    return s._replace(**fields)


def dynamic_arrays(s: KernelState) -> tuple[np.ndarray, ...]:
    """The dynamic fields ``(arm_f, grp_f, grp_i, fruit_i, misc)`` (the arrays themselves)."""
    return s.arm_f, s.grp_f, s.grp_i, s.fruit_i, s.misc


def with_dynamic_copies(s: KernelState, arrays: tuple[np.ndarray, ...] | None = None) -> KernelState:
    """The state with copies of its dynamic fields (or of ``arrays``, as from :func:`dynamic_arrays`)."""
    arm_f, grp_f, grp_i, fruit_i, misc = dynamic_arrays(s) if arrays is None else arrays
    return s._replace(arm_f=arm_f.copy(), grp_f=grp_f.copy(), grp_i=grp_i.copy(), fruit_i=fruit_i.copy(),
                      misc=misc.copy())


@njit(cache=True)
def copy_state(s: KernelState) -> KernelState:
    """Compiled: the state with copies of its dynamic fields (static fields shared)."""
    return KernelState(s.rp, s.pos, s.need, s.drop, s.appear, s.reach, s.grp_off, s.arm_group, s.arm_f.copy(),
                       s.grp_f.copy(), s.grp_i.copy(), s.fruit_i.copy(), s.misc.copy())


@njit(cache=True, inline="always")
def scratch_of(s: KernelState) -> KernelState:
    """Compiled: a scratch state for trial commits, sharing ``fruit_i`` (and the static fields) with ``s``."""
    return KernelState(s.rp, s.pos, s.need, s.drop, s.appear, s.reach, s.grp_off, s.arm_group, s.arm_f.copy(),
                       s.grp_f.copy(), s.grp_i.copy(), s.fruit_i, s.misc.copy())


@njit(cache=True)
def scratch_at(s: KernelState, pos: np.ndarray) -> KernelState:
    """Compiled: :func:`scratch_of` with fruits at ``pos [n, 3]`` (a planner's observed positions)."""
    return KernelState(s.rp, pos, s.need, s.drop, s.appear, s.reach, s.grp_off, s.arm_group, s.arm_f.copy(),
                       s.grp_f.copy(), s.grp_i.copy(), s.fruit_i, s.misc.copy())


@njit(cache=True, inline="always")
def load_into(scratch: KernelState, s: KernelState) -> None:
    """Compiled: copy the arm, group and counter fields of ``s`` into ``scratch`` (``fruit_i`` is shared)."""
    _copy_2d(scratch.arm_f, s.arm_f)
    _copy_2d(scratch.grp_f, s.grp_f)
    _copy_2d(scratch.grp_i, s.grp_i)
    dst, src = scratch.misc, s.misc
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def _copy_2d(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for small 2-D arrays of one shape, as a plain loop (cheaper than a slice assignment)."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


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
    return s.arm_f[:, AF_X]


@register_jitable
def arm_avails_s(s: KernelState) -> np.ndarray:
    """Time each arm may start a new approach ``[A]`` (a view)."""
    return s.arm_f[:, AF_AVAIL]


@register_jitable
def beam_zs(s: KernelState) -> np.ndarray:
    """Resting height of every beam ``[G]`` (a view)."""
    return s.grp_f[:, GF_Z]


@register_jitable
def group_helds_s(s: KernelState) -> np.ndarray:
    """End of the grasp holding each beam ``[G]`` (a view)."""
    return s.grp_f[:, GF_HELD]


@register_jitable
def statuses(s: KernelState) -> np.ndarray:
    """Status code of every fruit ``[n]`` (a view)."""
    return s.fruit_i[:, FI_STATUS]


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
    return s.grp_f[:, GF_FREE]


@register_jitable
def group_finished_flags(s: KernelState) -> np.ndarray:
    """Finished flag (1) of every group ``[G]`` (a view)."""
    return s.grp_i[:, GI_DONE]


@register_jitable
def in_flight_flags(s: KernelState) -> np.ndarray:
    """In-flight flag (1) of every fruit ``[n]`` (a view)."""
    return s.fruit_i[:, FI_INFLIGHT]


@njit(cache=True)
def track_until_s(s: KernelState, f: int, a: int) -> float:
    """Continuous platform motion: the last time arm ``a`` can start tracking fruit ``f``.

    A fruit at platform-frame x ``X - v t`` can be tracked by arm ``a`` until
    ``(X - x_min(a)) / v - (t_ext + t_grasp)`` (docs/model.md sec. 9).
    """
    rp = s.rp
    t_ext = axis_time(s.pos[f, 1], rp[RP_VY], rp[RP_AY])
    return (s.pos[f, 0] - rp[RP_ARM_X0 + 2 * a]) / rp[RP_VPLAT] - (t_ext + rp[RP_TGRASP])


# ----- the status rules ----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def invalid_status(num_arms: int) -> int:
    """Status code of an invalid target: ``2 * num_arms + 1`` (9 on the paper's robot)."""
    return 2 * num_arms + 1


@njit(cache=True, inline="always")
def is_picked(status, num_arms: int):  # noqa: ANN001, ANN201 - int or int array -> bool or bool array
    """Picked by some arm: status ``1 .. A`` (a scalar or element-wise on an array)."""
    return (status >= 1) & (status <= num_arms)


@njit(cache=True, inline="always")
def is_finished(status, num_arms: int):  # noqa: ANN001, ANN201 - int or int array -> bool or bool array
    """Nothing more to do for the fruit: picked (``1 .. A``) or invalid (``2A + 1``); scalar or array."""
    return ((status >= 1) & (status <= num_arms)) | (status == 2 * num_arms + 1)


@njit(cache=True, inline="always")
def is_retry(status, num_arms: int):  # noqa: ANN001, ANN201
    """Attempted and failed, still on the tree: status ``A + 1 .. 2A`` (scalar or array)."""
    return (status >= num_arms + 1) & (status <= 2 * num_arms)


@njit(cache=True, inline="always")
def is_detected(appear_s: float, t: float) -> bool:
    """A fruit appearing at ``appear_s`` is known at time ``t``."""
    return appear_s <= t + EPS


@njit(cache=True, inline="always")
def fruit_available(fruit_i: np.ndarray, appear: np.ndarray, num_arms: int, f: int, t: float) -> bool:
    """Fruit ``f`` may be assigned at ``t``: not finished, not being attempted, already detected.

    Takes the state's ``fruit_i`` and ``appear`` fields: in a loop over fruits, read them from
    the state once before the loop (a field read from a state inside a hot loop costs more
    than the test itself).
    """
    return (not is_finished(fruit_i[f, FI_STATUS], num_arms)
            and fruit_i[f, FI_INFLIGHT] == 0 and appear[f] <= t + EPS)


@register_jitable
def is_available(s: KernelState, f: int, t: float) -> bool:
    """Fruit ``f`` may be assigned at ``t`` (:func:`fruit_available` on the state)."""
    return fruit_available(s.fruit_i, s.appear, s.reach.shape[1], f, t)


@njit(cache=True)
def fill_available(s: KernelState, out: np.ndarray, g: int, t: float) -> None:
    """``out [>= n, >= arms of g]`` bool: True where (fruit, arm slot of group ``g``) is available at ``t``."""
    fruit_i, appear, reach = s.fruit_i, s.appear, s.reach
    num_arms = reach.shape[1]
    lo, hi = s.grp_off[g], s.grp_off[g + 1]
    out[:, :] = False
    for f in range(fruit_i.shape[0]):
        if fruit_available(fruit_i, appear, num_arms, f, t):
            for a in range(lo, hi):
                out[f, a - lo] = reach[f, a]


@njit(cache=True)
def available_mask(s: KernelState, g: int, t: float) -> np.ndarray:
    """Which (fruit, arm of group ``g``) decisions are available at ``t``, bool ``[n, arms of g]``."""
    out = np.zeros((s.fruit_i.shape[0], s.grp_off[g + 1] - s.grp_off[g]), dtype=np.bool_)
    fill_available(s, out, g, t)
    return out


def open_fruits(s: KernelState, t: float) -> np.ndarray:
    """Fruits available at ``t`` that some arm reaches, ids ``[m]`` (int64)."""
    ok = ~is_finished(statuses(s), num_arms(s)) & (s.fruit_i[:, FI_INFLIGHT] == 0) & (s.appear <= t + EPS)
    return np.flatnonzero(ok & s.reach.any(axis=1)).astype(np.int64)


def public_appear(appear: np.ndarray, t: float) -> np.ndarray:
    """A planner's view of detection times at ``t``: 0 for fruits seen, ``inf`` for those not yet."""
    return np.where(appear <= t + EPS, 0.0, np.inf)
