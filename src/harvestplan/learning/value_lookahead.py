"""One-step lookahead with a learned value: ``ppo``'s ``lookahead = k`` option (issue 11, session 12).

At each decision the policy's ``k`` best candidates (by its masked logits) are committed on
scratch copies of the simulator (``Simulator.decide``: the one time model, waits and beam
conflicts included), each advanced to its next decision point ``s'``. Their successors are
encoded and judged by the value network (:mod:`harvestplan.learning.value_net`) in **one**
batched forward, and the candidate with the least predicted makespan::

    Q(s, a) = t(s') + V(s')           (t(s') = the successor's decision time; a finished successor: its makespan)

is executed. Ties go to the policy's own choice (the first candidate); ``k = 1`` (or a state
with one candidate) is the policy's argmax without any successor being built. The successors are
rolled on a simulator of the **public** scene put in the real state (:func:`public_state`), so a
dynamic scene's hidden attempts stay hidden, as in ``ppo-best-of-k``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch as th

from harvestplan.learning.features import TIME_SCALE_S, FeatureLayout, ObservationEncoder
from harvestplan.learning.value_net import ValueNet, load_value, pad_tokens
from harvestplan.sim.simulator import Simulator

if TYPE_CHECKING:
    from pathlib import Path

    from harvestplan.robot.description import Robot
    from harvestplan.scene.scene import Scene


class PolicyRunner(Protocol):
    """What the lookahead needs of :class:`harvestplan.learning.policy_planner.PolicyRunner` (which imports this module)."""

    M: int
    _layout: FeatureLayout

    def encoder(self, num_fruits: int) -> ObservationEncoder:
        """The observation encoder for a scene of ``num_fruits``."""


def candidates(logits: np.ndarray, k: int) -> list[int]:
    """The ``k`` best available actions of ``logits [n * M]``, best first (stable order on ties)."""
    order = np.argsort(-logits, kind="stable")[:k]
    return [int(a) for a in order if np.isfinite(logits[a])]


def successor_tokens(runner: PolicyRunner, sim: Simulator, observed_m: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``(tokens [k, F], global [U])`` of a state: every active fruit (no token window), copies."""
    n = sim.num_fruits
    tok, glob = runner.encoder(n).encode_parts(sim, observed_m)
    rows = np.flatnonzero((tok[:n, 0] > 0.5) & (tok[:n, 1] < 0.5))
    return tok[rows].astype(np.float32), glob.astype(np.float32)


def predicted_makespans(runner: PolicyRunner, value: ValueNet, sims: list[Simulator],
                        observed_m: np.ndarray | None) -> np.ndarray:
    """``t(s') + V(s')`` in seconds for successor states ``sims`` (finished ones: their makespan), ``[len(sims)]``."""
    out = np.array([s.makespan_s for s in sims], dtype=np.float64)
    live = [i for i, s in enumerate(sims) if not s.done]
    if live:
        parts = [successor_tokens(runner, sims[i], observed_m) for i in live]
        tok = pad_tokens([p[0] for p in parts], runner._layout.fruit_feat)
        with th.inference_mode():
            v = value(th.as_tensor(tok), th.as_tensor(np.stack([p[1] for p in parts]))).numpy()
        for j, i in enumerate(live):
            out[i] = sims[i].now_s + TIME_SCALE_S * float(v[j])
    return out


def public_state(sim: Simulator, public_sim: Simulator) -> Simulator:
    """``public_sim`` (a simulator of the public scene) put in ``sim``'s state, without a trace; returned."""
    trace, sim.trace = sim.trace, None  # the snapshot would copy the real run's whole trace
    try:
        snap = sim.snapshot()
    finally:
        sim.trace = trace
    public_sim.restore(snap)
    return public_sim


def lookahead_action(runner: PolicyRunner, value: ValueNet, sim: Simulator, observed_m: np.ndarray | None,
                     logits: np.ndarray, k: int) -> int:
    """The flat action (``fruit * M + arm``) of the module docstring's rule for state ``sim`` (of the public scene)."""
    cands = candidates(logits, k)
    if len(cands) <= 1:
        return int(np.argmax(logits))
    after = []
    for a in cands:
        s = sim.copy(record_trace=False)
        s.decide(*divmod(a, runner.M))
        after.append(s)
    scores = predicted_makespans(runner, value, after, observed_m)
    return cands[int(np.argmin(scores))]  # argmin takes the first of equal scores: the policy's own choice


class Lookahead:
    """``ppo``'s ``lookahead`` option for one planner: the value file, loaded for a robot, and the public simulator.

    Args:
        k: Candidates per decision (>= 2).
        value_path: The value file (None: :func:`load_value` says how to make one).
    """

    def __init__(self, k: int, value_path: str | Path | None) -> None:
        self.k, self.value_path = int(k), value_path
        self._value: tuple[Robot, ValueNet] | None = None
        self._public: Simulator | None = None

    def load(self, robot: Robot) -> ValueNet:
        """The value network for ``robot`` (loaded the first time, and again when the robot changes)."""
        if self._value is None or self._value[0] is not robot:
            self._value = (robot, load_value(self.value_path, robot)[0])
        return self._value[1]

    def begin(self, robot: Robot, public_scene: Scene) -> None:
        """Load the value for ``robot`` and make the simulator of this run's public scene."""
        self.load(robot)
        self._public = Simulator(robot, public_scene, record_trace=False)

    def action(self, runner: PolicyRunner, sim: Simulator, observed_m: np.ndarray | None,
               logits: np.ndarray) -> tuple[int, int]:
        """``(fruit, arm)`` of the module docstring's rule at the real state ``sim``."""
        assert self._value is not None and self._public is not None, "begin() was not called"
        pub = public_state(sim, self._public)
        return divmod(lookahead_action(runner, self._value[1], pub, observed_m, logits, self.k), runner.M)
