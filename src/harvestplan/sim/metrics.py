"""What a run reports (MODEL.md sec. 7, the paper's Tables 2-5 and Fig. 6)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from harvestplan.robot.description import Robot
from harvestplan.sim import state as ks
from harvestplan.sim.state import KernelState
from harvestplan.sim.trace import STAGES, Trace


def _union_length(intervals: list[tuple[float, float]]) -> float:
    if not intervals:
        return 0.0
    ordered = sorted(intervals)
    total = 0.0
    cur_a, cur_b = ordered[0]
    for a, b in ordered[1:]:
        if a > cur_b:
            total += cur_b - cur_a
            cur_a, cur_b = a, b
        else:
            cur_b = max(cur_b, b)
    return total + cur_b - cur_a


@dataclass(frozen=True)
class SimResult:
    """Metrics of one run, plus its trace when it was recorded.

    Attributes:
        makespan_s: End of the last placement (the longer of the groups, Sec. 2.2).
        num_fruits: Fruits in the scene.
        picked: Fruits picked.
        remaining: Fruits still on the tree that some arm could reach (Table 3).
        invalid: Fruits with status invalid: unreachable plus dropped.
        unreachable: Fruits no arm can reach.
        dropped: Fruits dropped by a failed attempt.
        attempts: Pick attempts made.
        avg_time_per_attempt_s: makespan / attempts (Table 3's "average time").
        steps: Decision steps, passes included.
        truncated: The run hit k_max.
        group_busy_s / group_idle_s: Per group, time with at least one arm in a stage / the rest.
        arm_busy_s: Per arm, time in a stage (approach ... place).
        wait_s: Total waiting time by cause.
        energy_wh: Energy estimate (Table 5; assumed model, docs/model.md).
        pick_times_s: Per attempt, (fruit, arm, attempt no, pick time incl. waits, success).
        planning_time_s: Calculation time of the planner (set by the planner layer).
    """

    makespan_s: float
    num_fruits: int
    picked: int
    remaining: int
    invalid: int
    unreachable: int
    dropped: int
    attempts: int
    avg_time_per_attempt_s: float
    steps: int
    truncated: bool
    group_busy_s: tuple[float, ...] = ()
    group_idle_s: tuple[float, ...] = ()
    arm_busy_s: tuple[float, ...] = ()
    wait_s: dict[str, float] = field(default_factory=dict)
    energy_wh: float = float("nan")
    pick_times_s: tuple[tuple[int, int, int, float, bool], ...] = ()
    planning_time_s: float = 0.0
    trace: Trace | None = field(default=None, repr=False, compare=False)

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"makespan {self.makespan_s:.1f} s, picked {self.picked}/{self.num_fruits}, remaining {self.remaining}, "
            f"invalid {self.invalid} (unreachable {self.unreachable}, dropped {self.dropped})",
            f"attempts {self.attempts}, {self.avg_time_per_attempt_s:.2f} s per attempt, energy {self.energy_wh:.1f} Wh, "
            f"planning {self.planning_time_s:.3f} s",
        ]
        if self.group_busy_s:
            lines.append("group busy/idle s: " + ", ".join(f"{b:.1f}/{i:.1f}" for b, i in zip(self.group_busy_s, self.group_idle_s)))
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (without the trace)."""
        d = asdict(self)
        d.pop("trace")
        return d

    def with_planning_time(self, seconds: float) -> SimResult:
        """A copy with the planner's calculation time set."""
        return replace(self, planning_time_s=float(seconds))

    @classmethod
    def from_state(cls, robot: Robot, state: KernelState, trace: Trace | None, *, truncated: bool) -> SimResult:
        """Compute the metrics of a run so far from its kernel state (and trace, when recorded)."""
        status = ks.statuses(state)
        A = robot.num_arms
        num_fruits = int(status.shape[0])
        picked = int(np.sum(ks.is_picked(status, A)))
        invalid = int(np.sum(status == ks.invalid_status(A)))
        unreachable = int(np.sum(~state.reach.any(axis=1)))
        makespan = float(state.misc[ks.MI_MAKESPAN])
        attempts = int(np.sum(ks.attempts_made(state)) + np.sum(ks.in_flight(state)))
        counts = cls(
            makespan_s=makespan, num_fruits=num_fruits, picked=picked,
            remaining=num_fruits - picked - invalid, invalid=invalid, unreachable=unreachable,
            dropped=invalid - unreachable, attempts=attempts,
            avg_time_per_attempt_s=makespan / attempts if attempts else 0.0,
            steps=int(state.misc[ks.MI_STEPS]), truncated=bool(truncated),
        )
        tr = trace
        if tr is None:
            return counts
        arm_busy = []
        group_iv: list[list[tuple[float, float]]] = [[] for _ in range(robot.num_groups)]
        for a in range(A):
            iv = [(s.start_s, s.end_s) for s in tr.segments if s.arm_id == a and s.kind in STAGES]
            arm_busy.append(_union_length(iv))
            group_iv[int(robot.arm_group[a])].extend(iv)
        group_busy = [_union_length(iv) for iv in group_iv]
        waits: dict[str, float] = {}
        for s in tr.segments:
            if s.kind == "wait":
                waits[s.cause] = waits.get(s.cause, 0.0) + s.duration_s
        e = robot.energy
        move_s = {"x": 0.0, "y": 0.0, "z": 0.0}
        for m in tr.moves:
            move_s[m.axis] += m.duration_s
        gripper_s = sum(s.duration_s for s in tr.segments if s.kind in ("grasp", "place"))
        energy_j = (e.base_power_w * makespan + e.axis_x_power_w * move_s["x"] + e.axis_y_power_w * move_s["y"]
                    + e.axis_z_power_w * move_s["z"] + e.gripper_power_w * gripper_s)
        picks = tuple((at.fruit_id, at.arm_id, at.attempt_no, at.pick_time_s, at.success) for at in tr.attempts)
        return replace(
            counts,
            group_busy_s=tuple(group_busy),
            group_idle_s=tuple(max(0.0, makespan - b) for b in group_busy),
            arm_busy_s=tuple(arm_busy),
            wait_s=waits,
            energy_wh=energy_j / 3600.0,
            pick_times_s=picks,
            trace=tr,
        )
