"""The state S_k of the Markov game (Sec. 3.2.1) as one flat float32 vector.

S_k = (G, w_k, u_k^j): fruit coordinates G, target statuses w_k, and per group
u^j = (previous target, arm used, operational time so far); plus which group decides.
Scenes with fewer than ``n_max`` fruits are padded with rows of status invalid.

Layout (``A`` arms, ``M`` = most arms on one beam, ``G`` groups, ``C = 2A + 2`` status
codes, ``t_ref`` = :func:`reference_time_s`, ``H = t_ref * n_max / G``; every time feature
is clipped to ``[0, TIME_CAP = 10]``, every other feature lies in ``[0, 1]``)::

    obs = [ fruit block: n_max rows x F, fruit-major | G rows x U group block | G deciding one-hot ]
    obs[..., :n_max*F].reshape(n_max, F)        per-fruit features
    obs[..., n_max*F:n_max*F+G*U].reshape(G, U) per-group features
    obs[..., -G:]                               one-hot of the deciding group (all 0 once done)

Per-fruit features (F = 4 + C faithful, F = 4 + C + 2A + 1 with extra features):

    0, 1, 2   x, y, z normalised to the workspace box (0..1, clipped); 0 for padding
    3         status code w / (2A + 1)  (the paper's w_k, scaled to 0..1)
    4..4+C-1  one-hot of the status code (0 unvisited, 1..A picked by arm, A+1..2A failed
              by arm, 2A+1 invalid: unreachable, dropped, padding or not yet detected)
    extra: 4+C .. 4+C+A-1        reachable by arm a (0/1), global arm order
           4+C+A .. 4+C+2A-1     estimated time until arm a could have reached the fruit,
                                 / t_ref: max(avail_a - now, 0) + max(t_x, t_z) from the arm's
                                 resting x and its beam's resting z (kinematics.axis_time)
           4+C+2A                in flight (being attempted, outcome not yet known)

Per-group features (U = 2 + M faithful, U = 4 + 3M with extra features):

    0         previous target (f + 1) / n_max, 0 before the group's first decision
    1..M      one-hot of the arm (index within the group) used for it, all 0 before
    1+M       operational time so far / H: end of the group's last scheduled placement
    extra: 2+M            beam resting height z, normalised to the workspace
           3+M            time until the group is next free to decide, / t_ref
           4+M..4+2M-1    each arm's resting x, normalised (0 for a missing arm slot)
           4+2M..4+3M-1   each arm's time until available, / t_ref (0 for a missing slot)

Positions are the ones planners see (``scene.observed_m``); fruits not yet detected are
shown as padding (status invalid, coordinates 0) until they appear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from harvestplan.errors import FruitCapacityError
from harvestplan.game import _kernels as _k
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.simulator import Simulator

TIME_CAP = 10.0  # time features are clipped to [0, TIME_CAP] (ten reference picks / horizons)


def reference_time_s(robot: Robot) -> float:
    """One pick across the whole workspace box (eq. 5), the time unit of the features (s)."""
    b = robot.workspace_bounds()
    return float(robot.pick_time_s(b[0, 0], b[2, 0], b[:, 1]))


@dataclass(frozen=True)
class ObsLayout:
    """Where each part of the flat observation lies (see the module docstring).

    Attributes:
        n_max: Fruit rows (capacity).
        fruit_feat: Features per fruit row, F.
        num_groups: Groups (agents), G.
        group_feat: Features per group row, U.
        num_arms: Arms of the robot, A.
        max_arms_per_group: Arm slots per group, M.
        extra_features: Whether the optional features are on.
        fruit_names: Name of every per-fruit feature, length F.
        group_names: Name of every per-group feature, length U.
    """

    n_max: int
    fruit_feat: int
    num_groups: int
    group_feat: int
    num_arms: int
    max_arms_per_group: int
    extra_features: bool
    fruit_names: tuple[str, ...]
    group_names: tuple[str, ...]

    @classmethod
    def for_robot(cls, robot: Robot, n_max: int, extra_features: bool) -> ObsLayout:
        """The layout for ``robot`` with capacity ``n_max``."""
        A, M = robot.num_arms, robot.max_arms_per_group
        fruit = ["x", "y", "z", "status"] + [f"status_is_{c}" for c in range(2 * A + 2)]
        group = ["prev_target"] + [f"prev_arm_is_{m}" for m in range(M)] + ["op_time"]
        if extra_features:
            fruit += [f"reach_arm{a}" for a in range(A)] + [f"eta_arm{a}" for a in range(A)] + ["in_flight"]
            group += ["beam_z", "free_in"] + [f"arm{m}_x" for m in range(M)] + [f"arm{m}_avail_in" for m in range(M)]
        return cls(int(n_max), len(fruit), robot.num_groups, len(group), A, M, bool(extra_features),
                   tuple(fruit), tuple(group))

    @property
    def fruit_size(self) -> int:
        """Length of the fruit block, ``n_max * F``."""
        return self.n_max * self.fruit_feat

    @property
    def group_size(self) -> int:
        """Length of the group block, ``G * U``."""
        return self.num_groups * self.group_feat

    @property
    def size(self) -> int:
        """Length of the whole observation."""
        return self.fruit_size + self.group_size + self.num_groups

    @property
    def fruit_slice(self) -> slice:
        """Slice of the fruit block in the flat observation."""
        return slice(0, self.fruit_size)

    @property
    def group_slice(self) -> slice:
        """Slice of the group block."""
        return slice(self.fruit_size, self.fruit_size + self.group_size)

    @property
    def deciding_slice(self) -> slice:
        """Slice of the deciding-group one-hot."""
        return slice(self.fruit_size + self.group_size, self.size)

    def fruits(self, obs: np.ndarray) -> np.ndarray:
        """Per-fruit features, ``obs [..., size] -> [..., n_max, F]`` (a view when possible)."""
        return obs[..., self.fruit_slice].reshape(*obs.shape[:-1], self.n_max, self.fruit_feat)

    def groups(self, obs: np.ndarray) -> np.ndarray:
        """Per-group features, ``obs [..., size] -> [..., G, U]``."""
        return obs[..., self.group_slice].reshape(*obs.shape[:-1], self.num_groups, self.group_feat)

    def deciding(self, obs: np.ndarray) -> np.ndarray:
        """Deciding-group one-hot, ``obs [..., size] -> [..., G]``."""
        return obs[..., self.deciding_slice]

    def fruit_index(self, name: str) -> int:
        """Column of a per-fruit feature by name."""
        return self.fruit_names.index(name)

    def group_index(self, name: str) -> int:
        """Column of a per-group feature by name."""
        return self.group_names.index(name)


class ObservationBuilder:
    """Writes S_k into a preallocated buffer; one instance per environment.

    Args:
        robot: Robot description.
        n_max: Fruit capacity (padding target).
        extra_features: Add the optional per-arm reachability, time estimates and group poses.
    """

    def __init__(self, robot: Robot, n_max: int, extra_features: bool = False) -> None:
        self.robot = robot
        self.layout = ObsLayout.for_robot(robot, n_max, extra_features)
        lay = self.layout
        self._buf = np.zeros(lay.size, dtype=np.float32)
        self._fruit = self._buf[lay.fruit_slice].reshape(lay.n_max, lay.fruit_feat)
        self._group = self._buf[lay.group_slice].reshape(lay.num_groups, lay.group_feat)
        self._dec = self._buf[lay.deciding_slice]
        self._bounds = robot.workspace_bounds()
        self._span = np.maximum(self._bounds[:, 1] - self._bounds[:, 0], 1e-12)
        self._t_ref = reference_time_s(robot)
        self._horizon = self._t_ref * lay.n_max / lay.num_groups
        self._invalid = ks.invalid_status(robot.num_arms)
        self._c0 = 4  # first status one-hot column
        self._x0 = 4 + 2 * robot.num_arms + 2  # first extra fruit column
        self._grp_off = robot.group_arm_offsets
        self.observation_space = self._make_space()
        b, sp = self._bounds, self._span
        self._ints = np.array([self._invalid, self._x0, lay.max_arms_per_group], dtype=np.int64)  # _k.I_* layout
        self._scales = np.array([1.0 / lay.n_max, 1.0 / self._horizon, 1.0 / self._t_ref, TIME_CAP, b[0, 0],
                                 1.0 / sp[0], b[2, 0], 1.0 / sp[2]])  # _k.S_* layout

    def _make_space(self) -> spaces.Box:
        lay = self.layout
        high = np.ones(lay.size, dtype=np.float32)
        fr = lay.fruits(high)
        gr = lay.groups(high)
        gr[:, lay.group_index("op_time")] = TIME_CAP
        if lay.extra_features:
            fr[:, self._x0 + lay.num_arms: self._x0 + 2 * lay.num_arms] = TIME_CAP
            gr[:, lay.group_index("free_in")] = TIME_CAP
            m = lay.max_arms_per_group
            gr[:, 4 + 2 * m: 4 + 3 * m] = TIME_CAP
        return spaces.Box(np.zeros(lay.size, dtype=np.float32), high, dtype=np.float32)

    # ----- per episode -------------------------------------------------------------------
    def check_fits(self, scene: Scene) -> None:
        """Raise :class:`FruitCapacityError` when ``scene`` has more than ``n_max`` fruits."""
        if scene.num_fruits > self.layout.n_max:
            raise FruitCapacityError(
                f"the scene has {scene.num_fruits} fruits but the environment holds at most "
                f"n_max={self.layout.n_max}; create the environment with a larger n_max (or split the scene)"
            )

    def begin(self, scene: Scene, sim: Simulator) -> None:
        """Write the parts that do not change during an episode (raises when the scene does not fit)."""
        self.check_fits(scene)
        n = scene.num_fruits
        self._n = n
        self._fruit_n = self._fruit[:n]  # the view each step fills
        self._buf[:] = 0.0
        self._pos = np.array(scene.observed_m, dtype=np.float64, order="C")  # writeable: numba's fast path
        self._coords = np.clip((self._pos - self._bounds[:, 0]) / self._span, 0.0, 1.0).astype(np.float32)
        self._has_late = bool(np.any(sim.appear > 0))
        self._fruit[:, :3] = 0.0
        self._fruit[:n, :3] = self._coords
        self._fruit[n:, 3] = 1.0
        self._fruit[n:, self._c0 + self._invalid] = 1.0
        if self.layout.extra_features:
            A = self.layout.num_arms
            self._fruit[:n, self._x0: self._x0 + A] = sim.reach

    # ----- per step ----------------------------------------------------------------------
    def build(self, sim: Simulator, prev_fruit: np.ndarray, prev_arm: np.ndarray, op_time_s: np.ndarray) -> np.ndarray:
        """S_k of ``sim``'s current state (a fresh array of shape ``[layout.size]``).

        Args:
            sim: The episode's simulator.
            prev_fruit: Per group, the previous target (-1 for none), shape ``[G]``.
            prev_arm: Per group, the local arm index used for it (-1 for none), shape ``[G]``.
            op_time_s: Per group, end of its last scheduled placement, shape ``[G]``.
        """
        lay = self.layout
        st = sim.state
        if lay.extra_features:
            _k.fill_observation_arrays(st.fruit_i, st.appear, st.arm_f, st.grp_f, st.arm_group, st.rp, st.grp_off,
                                       self._fruit_n, self._group, self._dec, self._coords, self._pos,
                                       sim.deciding_group, prev_fruit, prev_arm, op_time_s, sim.now_s, self._ints,
                                       self._scales, self._has_late, True)
        else:  # fewer arrays for numba to unbox (about 0.3 us each)
            _k.fill_observation_faithful(st.fruit_i, st.appear, self._fruit_n, self._group, self._dec, self._coords,
                                         sim.deciding_group, prev_fruit, prev_arm, op_time_s, sim.now_s, self._ints,
                                         self._scales, self._has_late)
        return self._buf.copy()
