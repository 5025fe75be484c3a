"""The action a^j = (target, arm of the group) of Sec. 3.2.2, in two forms, and its masks.

* ``"flat"`` (default, for training): ``Discrete(n_max * M)`` with
  ``action = fruit * M + arm_local`` (``M`` = most arms on one beam). Its joint mask can
  forbid exactly the invalid (fruit, arm) pairs.
* ``"multi"`` (the paper's two components): ``MultiDiscrete([n_max, M])``, action
  ``[fruit, arm_local]``. Per-component masks (what sb3-contrib takes for MultiDiscrete)
  cannot forbid an invalid pair whose fruit and arm are each valid with something else;
  such a pair is a pass.

An action that is unavailable (padding row, missing arm slot, fruit picked, invalid, in
flight or out of that arm's reach) is the paper's **pass**: the state does not change and the
step count grows by one (Algorithm 1). The joint mask marks exactly the available actions;
in every non-terminal state at least one is available, because the simulator only hands the
turn to a group that has some available, reachable fruit.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from harvestplan.errors import ConfigError
from harvestplan.robot.description import Robot
from harvestplan.sim import state as ks
from harvestplan.sim.simulator import Simulator

ACTION_FORMS = ("flat", "multi")


class ActionCodec:
    """Encodes, decodes and masks actions for one robot and capacity.

    Args:
        robot: Robot description.
        n_max: Fruit capacity.
        form: ``"flat"`` or ``"multi"`` (see the module docstring).
    """

    def __init__(self, robot: Robot, n_max: int, form: str = "flat") -> None:
        if form not in ACTION_FORMS:
            raise ConfigError(f"unknown action form {form!r}; choose one of {list(ACTION_FORMS)}")
        self.form = form
        self.n_max = int(n_max)
        self.arms_per_group = robot.max_arms_per_group
        self.joint_size = self.n_max * self.arms_per_group
        self._grp_off = robot.group_arm_offsets
        self._joint = np.zeros(self.joint_size, dtype=bool)
        self._joint2d = self._joint.reshape(self.n_max, self.arms_per_group)
        if form == "flat":
            self.space: spaces.Space = spaces.Discrete(self.joint_size)
        else:
            self.space = spaces.MultiDiscrete([self.n_max, self.arms_per_group])

    def encode(self, fruit_id: int, arm_local: int) -> int | np.ndarray:
        """The action of this form for decision (fruit, arm index within the group)."""
        if self.form == "flat":
            return int(fruit_id) * self.arms_per_group + int(arm_local)
        return np.array([fruit_id, arm_local], dtype=np.int64)

    def decode(self, action: int | np.ndarray) -> tuple[int, int]:
        """``(fruit_id, arm_local)`` of an action of this form."""
        if self.form == "flat":
            return divmod(int(action), self.arms_per_group)
        a = np.asarray(action).reshape(-1)
        return int(a[0]), int(a[1])

    def update(self, sim: Simulator) -> np.ndarray:
        """Recompute the joint mask for ``sim``'s deciding group; returns the internal buffer.

        Same rule as :meth:`Simulator.available_mask` (the simulator's own availability
        predicate and reach matrix), compiled so it does not dominate a step.

        Returns:
            Bool array ``[n_max * M]`` (fruit-major, like the flat action); all False once
            the episode is over. The buffer is overwritten by the next call.
        """
        g = sim.deciding_group
        if g < 0:
            self._joint[:] = False
        else:
            ks.fill_available_from_python(sim.state, self._joint2d, g, sim.now_s)
        return self._joint

    @property
    def joint_mask(self) -> np.ndarray:
        """The last joint mask computed by :meth:`update` (a copy), shape ``[n_max * M]``."""
        return self._joint.copy()

    def policy_mask(self) -> np.ndarray:
        """The mask in the form a masked policy takes (a copy).

        Returns:
            ``"flat"``: the joint mask ``[n_max * M]``. ``"multi"``: the per-component masks
            concatenated, ``[n_max + M]`` (a fruit valid with some arm, an arm valid with
            some fruit), as sb3-contrib's MaskablePPO expects for MultiDiscrete.
        """
        if self.form == "flat":
            return self._joint.copy()
        return np.concatenate([self._joint2d.any(axis=1), self._joint2d.any(axis=0)])

    def is_available(self, fruit_id: int, arm_local: int) -> bool:
        """Whether the decoded action is available in the last masked state."""
        if not (0 <= fruit_id < self.n_max and 0 <= arm_local < self.arms_per_group):
            return False
        return bool(self._joint2d[fruit_id, arm_local])
