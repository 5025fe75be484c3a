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

import numpy as np

from harvestplan.sim.accessors import (  # noqa: F401 - the named accessors, re-exported
    accels_mps2,
    arm_avail_s,
    arm_avails_of,
    arm_avails_s,
    arm_x,
    arm_xs,
    arm_xs_of,
    attempts_made,
    beam_z,
    beam_zs,
    beam_zs_of,
    finish_group,
    forget_attempt,
    fruit_in_flight,
    fruit_status,
    grasp_place_s,
    group_finished,
    group_finished_flags,
    group_free_s,
    group_frees_of,
    group_frees_s,
    group_held_s,
    group_helds_s,
    in_flight,
    in_flight_flags,
    in_flight_flags_of,
    makespan_s,
    num_arms,
    num_fruits,
    num_groups,
    set_fruit_in_flight,
    speeds_mps,
    statuses,
    statuses_of,
    steps,
    track_until_s,
)
from harvestplan.sim.entry import call  # noqa: F401 - re-exported: state.call(kernel, s, *args)
from harvestplan.sim.layout import (  # noqa: F401 - the packing, re-exported
    AF_AVAIL,
    AF_MOVE_OK,
    AF_X,
    AF_X_PREV,
    EPS,
    FI_ATTEMPTS,
    FI_INFLIGHT,
    FI_STATUS,
    GF_FREE,
    GF_HELD,
    GF_MOTION_END,
    GF_OLD_END,
    GF_Z,
    GF_Z_HI,
    GF_Z_LO,
    GF_Z_PREV,
    GI_ARM,
    GI_DONE,
    GI_FRUIT,
    MI_COMMITS,
    MI_MAKESPAN,
    MI_STEPS,
    RP_ARM_X0,
    RP_AX,
    RP_AY,
    RP_AZ,
    RP_DX,
    RP_DZ,
    RP_TGRASP,
    RP_TPLACE,
    RP_VPLAT,
    RP_VX,
    RP_VY,
    RP_VZ,
    KernelState,
)
from harvestplan.util.jit import borrow, njit, register_jitable


def kernel_array(values: np.ndarray, dtype: type) -> np.ndarray:
    """A writeable C-contiguous copy of ``values`` for a state field.

    Scene arrays are read-only; numba types a read-only array on its slow path at every call,
    so the state holds writeable copies (kernels never write the static fields).
    """
    return np.array(values, dtype=dtype, order="C", copy=True)


RobotStart = tuple[np.ndarray, np.ndarray, np.ndarray]
"""The robot's part of a run's start, ``(arm_f, grp_f, grp_i)`` (:func:`robot_start`)."""


def initial_state(rp: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
                  reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray, home_x: np.ndarray,
                  home_z: np.ndarray) -> KernelState:
    """The start of a run: arms at ``home_x [A]``, beams at ``home_z [G]``, unreachable fruits invalid."""
    return start_state(rp, pos, need, drop, appear, reach, grp_off, arm_group, robot_start(home_x, home_z),
                       np.logical_not(reach.any(axis=1)))


def robot_start(home_x: np.ndarray, home_z: np.ndarray) -> RobotStart:
    """The robot's part of a start, ``(arm_f, grp_f, grp_i)``: arms at ``home_x [A]``, beams at ``home_z [G]``.

    The same for every run of a robot: build it once and hand it to :func:`start_state` (which copies it).
    """
    arm_f = np.zeros((len(home_x), 4))
    arm_f[:, AF_X] = home_x
    arm_f[:, AF_X_PREV] = home_x
    grp_f = np.zeros((len(home_z), 8))
    for col in (GF_Z, GF_Z_PREV, GF_Z_LO, GF_Z_HI):
        grp_f[:, col] = home_z
    grp_i = np.full((len(home_z), 3), -1, dtype=np.int64)
    grp_i[:, GI_DONE] = 0
    return arm_f, grp_f, grp_i


def start_state(rp: np.ndarray, pos: np.ndarray, need: np.ndarray, drop: np.ndarray, appear: np.ndarray,
                reach: np.ndarray, grp_off: np.ndarray, arm_group: np.ndarray,
                start: RobotStart, unreachable: np.ndarray) -> KernelState:
    """:func:`initial_state` from the robot's :func:`robot_start` and the fruits no arm reaches (``unreachable [n]``)."""
    fruit_i = np.zeros((len(pos), 3), dtype=np.int64)
    fruit_i[unreachable, FI_STATUS] = invalid_status(reach.shape[1])
    arm_f, grp_f, grp_i = start
    return KernelState(rp, pos, need, drop, appear, reach, grp_off, arm_group, arm_f.copy(), grp_f.copy(),
                       grp_i.copy(), fruit_i, np.zeros(4))


def with_fruit(s: KernelState, pos_m: np.ndarray, need: int, drop: int, appear_s: float,
               reach: np.ndarray) -> KernelState:
    """The state with one more fruit at ``pos_m [3]`` reachable by ``reach [A]`` (new arrays, ``s`` unchanged).

    The fruit is unvisited, or invalid when no arm reaches it.
    """
    return with_fruits(s, np.asarray(pos_m, np.float64).reshape(1, 3), np.array([need], np.int64),
                       np.array([drop], np.int64), np.array([appear_s], np.float64),
                       np.asarray(reach, np.bool_).reshape(1, -1))


def with_fruits(s: KernelState, pos_m: np.ndarray, need: np.ndarray, drop: np.ndarray, appear_s: np.ndarray,
                reach: np.ndarray) -> KernelState:
    """The state with ``k`` more fruits at ``pos_m [k, 3]`` (``need, drop, appear_s [k]``, ``reach [k, A]``).

    New arrays, ``s`` unchanged, each field copied once for the whole batch. The fruits are
    unvisited, or invalid when no arm reaches them.
    """
    rows = np.zeros((len(pos_m), 3), dtype=np.int64)
    rows[~reach.any(axis=1), FI_STATUS] = invalid_status(reach.shape[1])
    return s._replace(
        pos=np.concatenate([s.pos, np.asarray(pos_m, np.float64)]), need=np.concatenate([s.need, need.astype(np.int64)]),
        drop=np.concatenate([s.drop, drop.astype(np.int64)]),
        appear=np.concatenate([s.appear, appear_s.astype(np.float64)]),
        reach=np.concatenate([s.reach, reach.astype(np.bool_)]), fruit_i=np.concatenate([s.fruit_i, rows]))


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
def borrowed_state(s: KernelState) -> KernelState:
    """Compiled: ``s`` with every field a :func:`harvestplan.util.jit.borrow` view (no reference counts).

    Only for the call that received ``s``, which must stay alive while the views are used.
    """
    b = borrow
    return KernelState(b(s.rp), b(s.pos), b(s.need), b(s.drop), b(s.appear), b(s.reach), b(s.grp_off),
                       b(s.arm_group), b(s.arm_f), b(s.grp_f), b(s.grp_i), b(s.fruit_i), b(s.misc))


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
    _fill_available(s.fruit_i, s.appear, s.reach, s.grp_off, out, g, t)


def fill_available_from_python(s: KernelState, out: np.ndarray, g: int, t: float) -> None:
    """:func:`fill_available` called from Python (a hot loop: only the four fields it reads reach numba)."""
    _fill_available(s.fruit_i, s.appear, s.reach, s.grp_off, out, g, t)


@njit(cache=True)
def _fill_available(fruit_i: np.ndarray, appear: np.ndarray, reach: np.ndarray, grp_off: np.ndarray, out: np.ndarray,
                    g: int, t: float) -> None:
    """:func:`fill_available` on the state's arrays."""
    num_arms = reach.shape[1]
    lo, hi = grp_off[g], grp_off[g + 1]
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
