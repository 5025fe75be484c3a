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
from harvestplan.sim import core
from harvestplan.sim.simulator import Simulator

OUTCOMES = ("picked", "failed", "dropped")


class ClockedSimulator(Simulator):
    """A simulator driven by an outside clock (see the module docstring); same arguments as Simulator."""

    def _advance(self) -> int:
        return -1  # nobody decides until the robot asks (set_turn)

    def copy(self, *, record_trace: bool | None = None) -> Simulator:
        """A plain :class:`Simulator` in the same state (for rollouts that advance by themselves)."""
        new = super().copy(record_trace=record_trace)
        new.__class__ = Simulator  # same attributes; only _advance and copy differ
        new._deciding = self._deciding
        return new

    def in_flight_attempt(self, group: int) -> tuple[int, int] | None:
        """``(fruit_id, arm_id)`` of the group's unreported attempt, or None."""
        f = int(self.grp_i[group, core.GI_FRUIT])
        return None if f < 0 else (f, int(self.grp_i[group, core.GI_ARM]))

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
        for h in range(self.num_groups):
            if self.grp_i[h, core.GI_FRUIT] >= 0 and self.grp_f[h, core.GF_HELD] < time_s:
                self.grp_f[h, core.GF_HELD] = self.grp_f[h, core.GF_FREE] = time_s
        self.grp_i[:, core.GI_DONE] = 0
        self.grp_f[group, core.GF_FREE] = time_s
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
        held = float(self.grp_f[g, core.GF_HELD])
        delta = float(grasp_end_s) - held
        if delta != 0.0:
            self._shift(g, arm_id, held, delta)
        A = self.num_arms
        self.fruit_i[fruit_id, core.FI_ATTEMPTS] += 1
        self.fruit_i[fruit_id, core.FI_INFLIGHT] = 0
        self.fruit_i[fruit_id, core.FI_STATUS] = {"picked": 1 + arm_id, "failed": 1 + A + arm_id,
                                                  "dropped": self.robot.status_invalid}[outcome]
        self.grp_i[g, core.GI_FRUIT] = self.grp_i[g, core.GI_ARM] = -1
        return delta

    def _shift(self, g: int, arm: int, held_s: float, delta_s: float) -> None:
        af, gf = self.arm_f, self.grp_f
        af[arm, core.AF_MOVE_OK] += delta_s
        af[arm, core.AF_AVAIL] += delta_s
        gf[g, core.GF_HELD] += delta_s
        gf[g, core.GF_FREE] = gf[g, core.GF_HELD]
        own_motion = gf[g, core.GF_MOTION_END] <= held_s + core.EPS  # else a later push was scheduled
        if own_motion or delta_s > 0:
            gf[g, core.GF_MOTION_END] += delta_s
        self.misc[core.MI_MAKESPAN] = max(float(self.misc[core.MI_MAKESPAN]), float(af[arm, core.AF_AVAIL]))
