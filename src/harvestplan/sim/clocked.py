"""The simulator of an online session: the robot's clock says who decides when and how attempts end.

:class:`ClockedSimulator` predicts exactly like :class:`~harvestplan.sim.simulator.Simulator`
(:meth:`decide` commits a pick with the one kernel) but never advances by itself. The robot
hands a group the turn (:meth:`set_turn`, when it asks for work) and reports each attempt's
outcome and real grasp end (:meth:`report_attempt`); the prediction is then re-anchored on
the reported time, so the next decisions start from where the robot really is.

Its copies (what planners roll out on) are plain simulators: they predict the rest of the run
the usual way, every attempt in flight assumed to end at its predicted grasp end.
"""

from __future__ import annotations

from harvestplan.errors import InvalidDecisionError
from harvestplan.sim import state as ks
from harvestplan.sim.simulator import Simulator

OUTCOMES = ("picked", "failed", "dropped")


class ClockedSimulator(Simulator):
    """A simulator driven by an outside clock (see the module docstring); same arguments as Simulator."""

    _advances = False  # commit only; nobody decides until set_turn (core.decide_held)

    def reset(self) -> None:
        """Back to the start; nobody decides until the robot asks (:meth:`set_turn`)."""
        super().reset()
        self._deciding = -1


    def copy(self, *, record_trace: bool | None = None) -> Simulator:
        """A plain :class:`Simulator` in the same state (for rollouts that advance by themselves)."""
        new = super().copy(record_trace=record_trace)
        new.__class__ = Simulator  # same attributes; only _advance and copy differ
        new._deciding = self._deciding
        return new

    def in_flight_attempt(self, group: int) -> tuple[int, int] | None:
        """``(fruit_id, arm_id)`` of the group's unreported attempt, or None."""
        gi = self.state.grp_i
        f = int(gi[group, ks.GI_FRUIT])
        return None if f < 0 else (f, int(gi[group, ks.GI_ARM]))

    def set_turn(self, group: int, time_s: float) -> None:
        """Group ``group`` waits for a decision at ``time_s`` (the robot asks for work).

        Unreported grasps of other groups whose predicted end has passed hold their beams at
        least until ``time_s`` (a beam is never assumed free before the robot says so).

        Raises:
            InvalidDecisionError: no such group, or its own attempt is not reported yet.
        """
        if not 0 <= group < self.num_groups:
            raise InvalidDecisionError(f"group {group} does not exist; the robot has groups 0..{self.num_groups - 1}")
        busy = self.in_flight_attempt(group)
        if busy is not None:
            raise InvalidDecisionError(f"group {group} has an attempt on fruit {busy[0]} in flight; "
                                       "report its outcome before asking for the next assignment")
        gf, gi = self.state.grp_f, self.state.grp_i
        for h in range(self.num_groups):
            if gi[h, ks.GI_FRUIT] >= 0 and gf[h, ks.GF_HELD] < time_s:
                gf[h, ks.GF_HELD] = gf[h, ks.GF_FREE] = time_s
        gi[:, ks.GI_DONE] = 0
        gf[group, ks.GF_FREE] = time_s
        self._deciding = group

    def end_turn(self) -> None:
        """The group that had the turn takes nothing now (it asks again after the next event)."""
        self._deciding = -1

    def report_attempt(self, fruit_id: int, arm_id: int, outcome: str, grasp_end_s: float) -> float:
        """Apply the robot's outcome of an attempt and re-anchor on its real grasp end.

        The attempt's remaining predicted times (the hold of the beam, the arm's retraction
        and placement, the beam's own motion) move by ``delta = real - predicted`` grasp end.

        Returns:
            ``delta`` in seconds.

        Raises:
            InvalidDecisionError: no attempt of that arm on that fruit is in flight, or the
                outcome is not one of ``OUTCOMES``.
        """
        if outcome not in OUTCOMES:
            raise InvalidDecisionError(f"outcome {outcome!r} is not one of {OUTCOMES}")
        if not 0 <= arm_id < self.num_arms:
            raise InvalidDecisionError(f"arm {arm_id} does not exist; the robot has arms 0..{self.num_arms - 1}")
        g = int(self.arm_group[arm_id])
        if self.in_flight_attempt(g) != (fruit_id, arm_id):
            raise InvalidDecisionError(f"no attempt of arm {arm_id} on fruit {fruit_id} is in flight")
        st = self.state
        held = float(st.grp_f[g, ks.GF_HELD])
        delta = float(grasp_end_s) - held
        if delta != 0.0:
            self._shift(g, arm_id, held, delta)
        A = self.num_arms
        st.fruit_i[fruit_id, ks.FI_ATTEMPTS] += 1
        st.fruit_i[fruit_id, ks.FI_INFLIGHT] = 0
        st.fruit_i[fruit_id, ks.FI_STATUS] = {"picked": 1 + arm_id, "failed": 1 + A + arm_id,
                                              "dropped": ks.invalid_status(A)}[outcome]
        st.grp_i[g, ks.GI_FRUIT] = st.grp_i[g, ks.GI_ARM] = -1
        return delta

    def _shift(self, g: int, arm: int, held_s: float, delta_s: float) -> None:
        af, gf, misc = self.state.arm_f, self.state.grp_f, self.state.misc
        af[arm, ks.AF_MOVE_OK] += delta_s
        af[arm, ks.AF_AVAIL] += delta_s
        gf[g, ks.GF_HELD] += delta_s
        gf[g, ks.GF_FREE] = gf[g, ks.GF_HELD]
        own_motion = gf[g, ks.GF_MOTION_END] <= held_s + ks.EPS  # else a later push was scheduled
        if own_motion or delta_s > 0:
            gf[g, ks.GF_MOTION_END] += delta_s
        misc[ks.MI_MAKESPAN] = max(float(misc[ks.MI_MAKESPAN]), float(af[arm, ks.AF_AVAIL]))
