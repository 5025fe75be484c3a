"""The event-driven harvest simulator, driven decision by decision or by a whole plan.

    sim = Simulator(robot, scene)
    while not sim.done:
        g = sim.deciding_group                 # the group that waits (Algorithm 1)
        mask = sim.available_mask()            # [n, arms of g]
        fruit, arm_local = some_rule(sim)
        sim.decide(fruit, arm_local)           # a pass if unavailable
    result = sim.result()                      # metrics + trace

All timing comes from :mod:`harvestplan.sim.core`; this class holds the kernel state
(:class:`harvestplan.sim.state.KernelState`), records the trace, and offers snapshots so planners can roll out or replan from the middle
of a run.
"""

from __future__ import annotations

import copy as _copy
from dataclasses import dataclass

import numpy as np

from harvestplan.errors import InvalidDecisionError
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core
from harvestplan.sim import state as ks
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.platform_profile import SpeedProfile
from harvestplan.sim.recording import record_pick
from harvestplan.sim.setup import (  # noqa: F401 - K_MAX, robot_params, step_limit re-exported (their old home)
    K_MAX,
    leave_times_s,
    moving_reach,
    robot_arrays,
    robot_params,
    step_limit,
)
from harvestplan.sim.state import EPS, KernelState
from harvestplan.sim.trace import WAIT_CAUSES, Trace
from harvestplan.util.validate import is_exact_int

YIELD_BUMP_S = 1e-6  # a group that yields while another decides at the same instant wakes this much later


@dataclass(frozen=True)
class StepOutcome:
    """What one decision did. ``passed`` is True when the decision was unavailable (a pass)."""

    passed: bool
    group: int
    arm_id: int
    fruit_id: int
    decided_s: float
    start_s: float = 0.0
    grasp_end_s: float = 0.0
    place_end_s: float = 0.0
    wait_s: float = 0.0
    wait_cause: str = ""
    new_fruit: bool = False


@dataclass(frozen=True)
class Snapshot:
    """A frozen copy of a simulator's dynamic state (see :meth:`Simulator.restore`)."""

    arrays: tuple[np.ndarray, ...]
    deciding: int
    trace: Trace | None
    robot: Robot | None = None
    scene: Scene | None = None


class Simulator:
    """The one simulator (MODEL.md sec. 3-7).

    Args:
        robot: Robot description.
        scene: The true scene (the simulator knows the hidden attempt needs).
        k_max: Maximum number of decision steps (passes included) before truncation; default
            :func:`step_limit` (2000, or more for scenes above 250 fruits).
        record_trace: Keep segments, moves and attempts (needed for metrics beyond the
            makespan, plots and plan export); off for fast training rollouts.
        platform_speed_mps: Continuous platform motion (docs/model.md sec. 9): the scene's
            x is the platform frame at time 0 and every fruit's x moves at ``-v``; a fruit
            that has passed the arms' reach is invalid (missed). 0: the stationary model. A
            :class:`~harvestplan.sim.platform_profile.SpeedProfile`: the speed varies.
    """

    _advances = True  # a decision advances to the next deciding group (ClockedSimulator: an outside clock does)

    def __init__(self, robot: Robot, scene: Scene, *, k_max: int | None = None, record_trace: bool = True,
                 platform_speed_mps: float | SpeedProfile = 0.0) -> None:
        if not isinstance(robot, Robot) or not isinstance(scene, Scene):
            raise InvalidDecisionError(f"Simulator(robot, scene) needs a Robot and a Scene, got {type(robot).__name__} "
                                       f"and {type(scene).__name__}; load them with load_robot() and load_scene()")
        self.robot = robot
        self.scene = scene
        self.k_max = step_limit(scene) if k_max is None else int(k_max)
        self.record_trace = record_trace
        self.num_fruits = scene.num_fruits
        self.num_arms = robot.num_arms
        self.num_groups = robot.num_groups
        profile: SpeedProfile | None
        if isinstance(platform_speed_mps, SpeedProfile):
            profile, v = platform_speed_mps, platform_speed_mps.max_speed_mps
        else:
            profile, v = None, float(platform_speed_mps)
        if not (0.0 <= v < robot.axis_x.v_max_mps):
            raise InvalidDecisionError(f"platform speed {v} m/s must be >= 0 and below the arms' x speed "
                                       f"{robot.axis_x.v_max_mps} m/s (the arms could not track the fruit)")
        self.platform_speed_mps = v  # the top speed under a profile
        self.platform_profile = profile
        self.rp, self.grp_off, self.arm_group, self._start = robot_arrays(robot, v, profile)
        self._xz_limits = tuple(self.rp[[ks.RP_VX, ks.RP_AX, ks.RP_VZ, ks.RP_AZ]].tolist())  # the trace's move times
        self.pos = ks.kernel_array(scene.positions_m, np.float64)
        self.need = ks.kernel_array(scene.attempts_needed, np.int64)
        self.drop = ks.kernel_array(scene.drop_attempt, np.int64)
        self.appear = ks.kernel_array(scene.appear_time_s, np.float64)
        reach = robot.reach_matrix(self.pos) if v == 0 else moving_reach(robot, self.pos)
        self.reach = ks.kernel_array(reach, np.bool_)
        self.unreachable = np.logical_not(self.reach.any(axis=1))
        self.leave = leave_times_s(robot, self.pos, self.reach, v, profile) if v > 0 else None
        self._out = np.zeros(core.OUT_PUSH0 + core.PUSH_STRIDE * (self.num_arms + self.num_groups))
        self.reset()

    # ----- lifecycle ----------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the start: arms at their ready positions, every reachable fruit status 0."""
        self.state: KernelState = ks.start_state(self.rp, self.pos, self.need, self.drop, self.appear, self.reach,
                                                 self.grp_off, self.arm_group, self._start, self.unreachable)
        self.trace = Trace.for_robot(self.robot) if self.record_trace else None
        self._yield_s = np.full(self.num_groups, -np.inf)  # per group, when it last yielded (yield_turn)
        self._deciding = self._advance()

    def _advance(self, g: int | None = None) -> int:
        """The next deciding group (``g`` when the kernel already advanced); under continuous
        motion, fruits no arm can track any more are expired first (``core.expire``)."""
        g = int(ks.call(core.advance, self.state)) if g is None else int(g)
        while self.leave is not None and g >= 0:
            t = float(self.state.grp_f[g, ks.GF_FREE])
            core.expire(t, self.state.fruit_i, self.leave, self.num_arms)
            if ks.call(core.group_has_work, self.state, g, t):
                break
            g = int(ks.call(core.advance, self.state))  # the group sleeps until its next event
        return g

    def add_fruit(self, position_m: np.ndarray, *, appear_s: float = 0.0, attempts_needed: int = 1,
                  drop_attempt: int = 0) -> int:
        """A fruit detected during the run (an online session): append it; returns its fruit id.

        The fruit can be assigned from ``appear_s`` on; one that no arm reaches is invalid
        (status 9). Under continuous motion ``position_m`` is in the platform frame at time 0, as
        the scene's, its reach is along the platform's travel and it is missed once no arm could
        track it any more, exactly as a fruit of the scene. The fruit arrays grow by one row (new arrays, so copies and snapshots
        made before keep theirs; a snapshot restores only into a simulator of its size).
        Several fruits at once: :meth:`add_fruits` (one copy of the arrays for all).
        """
        p = np.asarray(position_m, dtype=np.float64).reshape(1, 3)  # one fruit: exactly three coordinates
        return int(self.add_fruits(p, appear_s=appear_s, attempts_needed=attempts_needed, drop_attempt=drop_attempt)[0])

    def add_fruits(self, positions_m: np.ndarray, *, appear_s: float | np.ndarray = 0.0,
                   attempts_needed: int | np.ndarray = 1, drop_attempt: int | np.ndarray = 0) -> np.ndarray:
        """:meth:`add_fruit` for ``k`` fruits at ``positions_m [k, 3]`` at once; returns their ids ``[k]``.

        ``appear_s``, ``attempts_needed`` and ``drop_attempt`` are one value for all or one per
        fruit. The arrays are copied once for the batch (a detection of 40 fruits: one copy).
        """
        p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
        k = len(p)
        appear = np.broadcast_to(np.asarray(appear_s, dtype=np.float64), (k,))
        need, drop = (np.broadcast_to(np.asarray(v), (k,)) for v in (attempts_needed, drop_attempt))
        bad = ~(np.isfinite(p).all(axis=1) & np.isfinite(appear) & (appear >= 0) & (need >= 1))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InvalidDecisionError(f"fruit {p[i].tolist()} (appear {appear[i]} s): needs a finite position, a "
                                       "finite time >= 0 and attempts_needed >= 1")
        return self._append(p, appear, need, drop)

    def _append(self, p: np.ndarray, appear: np.ndarray, need: np.ndarray, drop: np.ndarray) -> np.ndarray:
        """Append checked fruits ``p [k, 3]`` to the state (one copy of each array); their ids ``[k]``."""
        moving = self.leave is not None  # continuous motion: the reach along the platform's travel, and leave times
        reach = moving_reach(self.robot, p) if moving else self.robot.reach_matrix(p)
        if moving:
            self.leave = np.concatenate([self.leave, leave_times_s(self.robot, p, reach, self.platform_speed_mps,
                                                                   self.platform_profile)])
        st = self.state = ks.with_fruits(self.state, p, need, drop, appear, reach)
        self.pos, self.need, self.drop, self.appear, self.reach = st.pos, st.need, st.drop, st.appear, st.reach
        self.unreachable = np.concatenate([self.unreachable, ~reach.any(axis=1)])
        first = self.num_fruits
        self.num_fruits += len(p)
        return np.arange(first, self.num_fruits, dtype=np.int64)

    # ----- what a decision maker sees -------------------------------------------------------
    @property
    def deciding_group(self) -> int:
        """Index of the group that waits for a decision, or -1 when the episode is over."""
        return -1 if self.done else self._deciding

    @property
    def now_s(self) -> float:
        """Time of the pending decision (or the makespan once done)."""
        if self._deciding < 0:
            return self.makespan_s
        return float(self.state.grp_f[self._deciding, ks.GF_FREE])

    @property
    def steps(self) -> int:
        """Decision steps so far, passes included."""
        return int(self.state.misc[ks.MI_STEPS])

    @property
    def makespan_s(self) -> float:
        """End of the last placement (or avoidance move) scheduled so far."""
        return float(self.state.misc[ks.MI_MAKESPAN])

    @property
    def terminated(self) -> bool:
        """No group can take another assignment (all fruit picked, invalid or out of reach)."""
        return self._deciding < 0

    @property
    def truncated(self) -> bool:
        """The step limit k_max was reached first."""
        return self._deciding >= 0 and bool(self.state.misc[ks.MI_STEPS] >= self.k_max)

    @property
    def done(self) -> bool:
        """Terminated or truncated."""
        return self._deciding < 0 or bool(self.state.misc[ks.MI_STEPS] >= self.k_max)  # read often: no property calls

    @property
    def status(self) -> np.ndarray:
        """Target status codes w (MODEL.md sec. 5), shape ``[n]`` (a copy)."""
        return ks.statuses(self.state).copy()

    @property
    def in_flight(self) -> np.ndarray:
        """Fruits being attempted right now (outcome not yet known), shape ``[n]`` bool."""
        return ks.in_flight(self.state)

    def group_arms(self, g: int) -> range:
        """Global arm ids of group ``g``, left to right."""
        return range(int(self.grp_off[g]), int(self.grp_off[g + 1]))

    def available_mask(self, g: int | None = None) -> np.ndarray:
        """Which (fruit, arm of group ``g``) decisions are available now, shape ``[n, arms of g]``."""
        g = self._deciding if g is None else g
        if g < 0:
            return np.zeros((self.num_fruits, 0), dtype=bool)
        return ks.call(ks.available_mask, self.state, g, self.now_s)

    def arm_positions(self) -> np.ndarray:
        """Resting end-effector position of every arm after all committed motion, shape ``[A, 3]``."""
        z = ks.beam_zs(self.state)[self.arm_group]
        return np.stack([ks.arm_xs(self.state), np.zeros(self.num_arms), z], axis=1)

    # ----- acting ------------------------------------------------------------------------
    def decide(self, fruit_id: int, arm_local: int) -> StepOutcome:
        """Take decision (target, arm of the waiting group); an unavailable one is a pass."""
        if self.done:
            raise InvalidDecisionError("the episode is over; call reset() before deciding again")
        g = self._deciding
        arms = self.group_arms(g)
        if not (type(fruit_id) is int and type(arm_local) is int) and not (is_exact_int(fruit_id)
                                                                           and is_exact_int(arm_local)):
            raise InvalidDecisionError(f"decide(fruit_id, arm_local) takes integers, got {fruit_id!r} and {arm_local!r}; "
                                       "pass the fruit index and the arm's index within the deciding group")
        if not 0 <= arm_local < len(arms):
            raise InvalidDecisionError(f"group {g} has {len(arms)} arms; arm index {arm_local} does not exist")
        if not 0 <= fruit_id < self.num_fruits:
            raise InvalidDecisionError(f"fruit index {fruit_id} out of range [0, {self.num_fruits})")
        arm = arms.start + int(arm_local)
        f = int(fruit_id)
        t = self.now_s
        attempts_before = int(ks.attempts_made(self.state)[f])
        out = self._out
        st = self.state
        nxt = core.decide_arrays(st.rp, st.pos, st.need, st.drop, st.appear, st.reach, st.grp_off, st.arm_f, st.grp_f,
                                 st.grp_i, st.fruit_i, st.misc, g, f, arm, t, out, self._advances)
        if nxt == -2:
            return self.pass_turn(f, arm)
        if self.trace is not None:
            self._record(g, f, arm, t, out, attempts_before + 1)
        self._deciding = self._advance(int(nxt))
        return StepOutcome(
            False, g, arm, f, t, float(out[core.OUT_START]), float(out[core.OUT_GRASP_END]),
            float(out[core.OUT_PLACE_END]), float(out[core.OUT_START] - out[core.OUT_WAIT_FROM]),
            WAIT_CAUSES[int(out[core.OUT_CAUSE])], attempts_before == 0,
        )

    def pass_turn(self, fruit_id: int = -1, arm_id: int = -1) -> StepOutcome:
        """The paper's pass (Algorithm 1): an unavailable decision; only the step count changes.

        Callers with decisions the simulator cannot name (a padding row of the Markov game)
        pass through here directly.
        """
        if self.done:
            raise InvalidDecisionError("the episode is over; call reset() before deciding again")
        self.state.misc[ks.MI_STEPS] += 1
        return StepOutcome(True, self._deciding, arm_id, fruit_id, self.now_s)

    def yield_turn(self) -> None:
        """The waiting group takes nothing now, but may later: it waits for the next event.

        The group sleeps until another group next becomes free (an attempt outcome, after
        which a replanner may hand it work) or until a fruit it can reach is detected; it is
        finished when no such event is left. A group that yields while another group decides
        at the same instant wakes just after that decision. Not a decision step.
        """
        if self.done:
            raise InvalidDecisionError("the episode is over; call reset() first")
        g, t = self._deciding, self.now_s
        grp_f, grp_i = self.state.grp_f, self.state.grp_i
        ys = self._yield_s
        # another group's wake-up just after its own yield is no event (else two groups that both have
        # nothing they can do now wake each other every microsecond until the step limit)
        others = [float(grp_f[h, ks.GF_FREE]) for h in range(self.num_groups) if h != g and grp_i[h, ks.GI_DONE] == 0
                  and not float(grp_f[h, ks.GF_FREE]) <= ys[h] + YIELD_BUMP_S + EPS]
        ys[g] = t
        arms = self.group_arms(g)
        open_ = ~ks.is_finished(ks.statuses(self.state), self.num_arms)
        late = self.appear[(self.appear > t + EPS) & open_ & self.reach[:, arms.start:arms.stop].any(axis=1)]
        later = [x for x in others if x > t + EPS] + [float(x) for x in late if np.isfinite(x)]
        if any(x <= t + EPS for x in others):
            grp_f[g, ks.GF_FREE] = t + YIELD_BUMP_S
        elif later:
            grp_f[g, ks.GF_FREE] = min(later)
        else:
            grp_i[g, ks.GI_DONE] = 1
        self._deciding = self._advance()

    def wait_until(self, time_s: float) -> None:
        """The waiting group takes nothing before ``time_s``: it becomes free again then (a plan's clock).

        Not a decision step; a time not after now changes nothing but hands the turn on as the
        kernel orders it (the replay of stop-and-go's window plans under motion, rows/replay.py).
        """
        if self.done:
            raise InvalidDecisionError("the episode is over; call reset() first")
        g = self._deciding
        if time_s > self.now_s:
            self.state.grp_f[g, ks.GF_FREE] = float(time_s)
            self._deciding = self._advance()

    def finish_group(self) -> None:
        """The waiting group takes no further assignment (a plan ran out); not a decision step."""
        if self.done:
            raise InvalidDecisionError("the episode is over; call reset() first")
        self.state.grp_i[self._deciding, ks.GI_DONE] = 1
        self._deciding = self._advance()

    def _record(self, g: int, f: int, arm: int, t: float, out: np.ndarray, attempt_no: int) -> None:
        """Append the committed pick in ``out`` to the trace (:func:`harvestplan.sim.recording.record_pick`)."""
        record_pick(self, g, f, arm, t, out, attempt_no)

    # ----- snapshots ---------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """Freeze the dynamic state; :meth:`restore` returns to it."""
        arrays = tuple(a.copy() for a in ks.dynamic_arrays(self.state))
        return Snapshot(arrays, self._deciding, None if self.trace is None else self.trace.copy(), self.robot, self.scene)

    def restore(self, snap: Snapshot) -> None:
        """Return to a state taken by :meth:`snapshot` (on this simulator or a copy of it).

        Raises:
            InvalidDecisionError: the snapshot was taken on another robot or on a scene with another
                number of fruits (the public view of the same scene is fine: planners roll out on it).
        """
        if not isinstance(snap, Snapshot):
            raise InvalidDecisionError(f"restore() takes a Snapshot from snapshot(), got {type(snap).__name__}")
        if not (snap.robot is self.robot or snap.robot == self.robot):
            raise InvalidDecisionError("this snapshot was taken on another robot; restore it on a simulator of that robot")
        if [a.shape for a in snap.arrays] != [a.shape for a in ks.dynamic_arrays(self.state)]:
            raise InvalidDecisionError("this snapshot's state has other sizes (another number of fruits or arms); restore it "
                                       "on a simulator of the same scene (or its public view)")
        self.state = ks.with_dynamic_copies(self.state, snap.arrays)
        self._yield_s = np.full(self.num_groups, -np.inf)
        self._deciding = snap.deciding
        self.trace = None if snap.trace is None else snap.trace.copy()

    def copy(self, *, record_trace: bool | None = None) -> Simulator:
        """An independent simulator in the same state (optionally with trace recording changed)."""
        new = _copy.copy(self)
        new.restore(self.snapshot())
        new._out = np.zeros_like(self._out)
        if record_trace is not None:
            new.record_trace = record_trace
            if not record_trace:
                new.trace = None
            elif new.trace is None:
                new.trace = Trace.for_robot(self.robot)
        return new

    # ----- results -----------------------------------------------------------------------
    def result(self) -> SimResult:
        """Metrics (and the trace, if recorded) of the run so far."""
        return SimResult.from_state(self.robot, self.state, self.trace, truncated=self.truncated)
