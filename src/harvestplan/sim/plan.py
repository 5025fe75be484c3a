"""Fixed plans: one ordered queue of (fruit, arm) per group, executed by the simulator.

A plan is what an offline planner produces and what a controller replays. Execution follows
one rule (see :func:`harvestplan.sim.plan_run.run_plan_kernel`): whenever a group waits, it
takes its next queue entry whose fruit is still available; a group whose queue runs out is
finished. :func:`execute_plan` runs it through the step-by-step :class:`Simulator` and keeps
the trace; :class:`FastPlanEvaluator` runs the same rule in one compiled call (makespan only),
for search planners.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harvestplan.errors import PlanError
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import core, plan_run
from harvestplan.sim import state as ks
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.simulator import Simulator
from harvestplan.util.validate import is_exact_int


@dataclass(frozen=True)
class Plan:
    """Per group, the ordered (fruit id, global arm id) picks.

    Attributes:
        queues: ``queues[g]`` is group ``g``'s list of ``(fruit_id, arm_id)`` in order.
    """

    queues: tuple[tuple[tuple[int, int], ...], ...]

    @classmethod
    def from_lists(cls, queues: Sequence[Sequence[tuple[int, int]]]) -> Plan:
        """Build from nested lists of ``(fruit_id, arm_id)`` integers (1.7, "1" or True are refused)."""
        try:
            entries = [[(f, a) for f, a in q] for q in queues]
        except (TypeError, ValueError):
            raise PlanError("a plan is a list (per group) of lists of (fruit_id, arm_id) pairs") from None
        for q in entries:
            for f, a in q:
                if not (is_exact_int(f) and is_exact_int(a)):
                    raise PlanError(f"plan entry ({f!r}, {a!r}): fruit and arm ids must be integers")
        return cls(tuple(tuple((int(f), int(a)) for f, a in q) for q in entries))

    @classmethod
    def from_arm_sequences(cls, robot: Robot, sequences: Sequence[Sequence[int]]) -> Plan:
        """From one fruit sequence per arm: a group alternates between its arms' sequences.

        Alternation is how a group overlaps one arm's retract-place with the other arm's
        approach (Fig. 2e); an arm whose sequence has run out leaves the rest to its siblings.
        """
        if len(sequences) != robot.num_arms:
            raise PlanError(f"expected {robot.num_arms} arm sequences, got {len(sequences)}")
        queues = []
        for g in range(robot.num_groups):
            arms = list(range(int(robot.group_arm_offsets[g]), int(robot.group_arm_offsets[g + 1])))
            ptr = {a: 0 for a in arms}
            q: list[tuple[int, int]] = []
            turn = 0
            while any(ptr[a] < len(sequences[a]) for a in arms):
                a = arms[turn % len(arms)]
                turn += 1
                if ptr[a] < len(sequences[a]):
                    q.append((int(sequences[a][ptr[a]]), a))
                    ptr[a] += 1
            queues.append(q)
        return cls.from_lists(queues)

    @property
    def num_groups(self) -> int:
        """Number of queues."""
        return len(self.queues)

    def validate(self, robot: Robot, num_fruits: int) -> None:
        """Raise :class:`PlanError` when the plan does not fit the robot or the scene."""
        if self.num_groups != robot.num_groups:
            raise PlanError(f"plan has {self.num_groups} group queues but the robot has {robot.num_groups} groups")
        for g, q in enumerate(self.queues):
            for f, a in q:
                if not 0 <= f < num_fruits:
                    raise PlanError(f"plan names fruit {f}, but the scene has {num_fruits} fruits (0..{num_fruits - 1})")
                if not 0 <= a < robot.num_arms or int(robot.arm_group[a]) != g:
                    raise PlanError(f"plan puts arm {a} in group {g}'s queue; that arm is not in group {g}")

    def to_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_fruit [G, L], q_arm [G, L], q_len [G])`` for the kernel."""
        length = max([len(q) for q in self.queues] + [1])
        qf = np.full((self.num_groups, length), -1, dtype=np.int64)
        qa = np.full((self.num_groups, length), -1, dtype=np.int64)
        for g, q in enumerate(self.queues):
            for i, (f, a) in enumerate(q):
                qf[g, i], qa[g, i] = f, a
        return qf, qa, np.array([len(q) for q in self.queues], dtype=np.int64)


def execute_plan(robot: Robot, scene: Scene, plan: Plan, *, record_trace: bool = True,
                 k_max: int | None = None, sim: Simulator | None = None, deadline_s: float = float("inf")) -> SimResult:
    """Run ``plan`` through the step-by-step simulator (the reference path) and report.

    A group that waits at or after ``deadline_s`` takes no further entry (it is finished, as
    when its queue runs out); picks decided before it run to their end. A stop of a
    stop-and-go row run uses it for its dwell cap (``harvestplan.rows``).
    """
    if not isinstance(plan, Plan):
        raise PlanError(f"execute_plan() takes a Plan, got {type(plan).__name__}; build one with Plan.from_lists()")
    plan.validate(robot, scene.num_fruits)
    sim = Simulator(robot, scene, k_max=k_max, record_trace=record_trace) if sim is None else sim
    ptr = [0] * plan.num_groups
    while not sim.done:
        g = sim.deciding_group
        if sim.now_s >= deadline_s - core.EPS:
            sim.finish_group()
            continue
        mask = sim.available_mask(g)
        lo = int(robot.group_arm_offsets[g])
        chosen = None
        q = plan.queues[g]
        while ptr[g] < len(q):
            f, a = q[ptr[g]]
            ptr[g] += 1
            if mask[f, a - lo]:
                chosen = (f, a - lo)
                break
        if chosen is None:
            sim.finish_group()
        else:
            sim.decide(*chosen)
    return sim.result()


_INT64 = np.dtype(np.int64)


class FastPlanEvaluator:
    """Makespans of many plans on one robot and scene, each in one compiled call.

    Example:
        >>> ev = FastPlanEvaluator(robot, scene)
        >>> ev.makespan(plan)
    """

    def __init__(self, robot: Robot, scene: Scene, *, k_max: int | None = None) -> None:
        if not isinstance(robot, Robot) or not isinstance(scene, Scene):
            raise PlanError(f"FastPlanEvaluator(robot, scene) needs a Robot and a Scene, got {type(robot).__name__} "
                            f"and {type(scene).__name__}")
        self._sim = Simulator(robot, scene, k_max=k_max, record_trace=False)
        self.robot, self.scene, self.k_max = robot, scene, self._sim.k_max
        s = self._sim
        self._init = s.snapshot()
        self._init_state = ks.with_dynamic_copies(s.state)
        self._num_groups = robot.num_groups
        self._len_shape = (robot.num_groups,)

    def _run(self, qf: np.ndarray, qa: np.ndarray, ql: np.ndarray) -> Simulator:
        s = self._sim
        s.restore(self._init)
        ks.call(plan_run.run_plan_kernel, s.state, qf, qa, ql, self.k_max)
        return s

    def makespan(self, plan: Plan) -> float:
        """Makespan of ``plan`` (the same number :func:`execute_plan` reports)."""
        return self.makespan_arrays(*self._arrays(plan))

    def _arrays(self, plan: Plan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not isinstance(plan, Plan):
            raise PlanError(f"expected a Plan, got {type(plan).__name__}; build one with Plan.from_lists()")
        plan.validate(self.robot, self.scene.num_fruits)
        return plan.to_arrays()

    def _check_arrays(self, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray) -> None:
        G = self._num_groups
        for name, a in (("q_fruit", q_fruit), ("q_arm", q_arm), ("q_len", q_len)):
            if not isinstance(a, np.ndarray) or a.dtype != _INT64:
                raise PlanError(f"{name} must be an int64 numpy array (see Plan.to_arrays())")
        if q_fruit.ndim != 2 or q_fruit.shape != q_arm.shape or q_fruit.shape[0] != G or q_len.shape != self._len_shape:
            raise PlanError(f"kernel-form plan needs q_fruit, q_arm of shape [{G}, L] and q_len of shape [{G}]")
        lengths = q_len.tolist()  # a few groups: Python's min/max on a list cost far less than np.any
        if lengths and (min(lengths) < 0 or max(lengths) > q_fruit.shape[1]):
            raise PlanError(f"q_len must be in [0, {q_fruit.shape[1]}]")

    def makespan_arrays(self, q_fruit: np.ndarray, q_arm: np.ndarray, q_len: np.ndarray) -> float:
        """Makespan of a plan already in kernel form (see :meth:`Plan.to_arrays`)."""
        if not (type(q_fruit) is np.ndarray and type(q_arm) is np.ndarray and type(q_len) is np.ndarray  # noqa: E721
                and q_fruit.dtype is _INT64 and q_arm.dtype is _INT64 and q_len.dtype is _INT64
                and q_len.shape == self._len_shape and q_fruit.ndim == 2 and q_fruit.shape == q_arm.shape
                and q_fruit.shape[0] == self._num_groups):
            self._check_arrays(q_fruit, q_arm, q_len)  # the slow path says what is wrong (or that it is fine)
        lengths = q_len.tolist()  # a few groups: Python's min/max on a list cost far less than np.any
        if lengths and (min(lengths) < 0 or max(lengths) > q_fruit.shape[1]):
            raise PlanError(f"q_len must be in [0, {q_fruit.shape[1]}]")
        return float(ks.call(plan_run.run_plan_from, self._init_state, q_fruit, q_arm, q_len, self.k_max))

    def evaluate(self, plan: Plan) -> tuple[float, int]:
        """``(makespan_s, remaining fruits)`` of ``plan``."""
        s = self._run(*self._arrays(plan))
        remaining = int(np.sum(~ks.is_finished(ks.statuses(s.state), s.num_arms)))
        return s.makespan_s, remaining
