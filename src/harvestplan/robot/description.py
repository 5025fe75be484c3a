"""Robot descriptions: groups of arms on shared beams, axis limits, safety distances, times.

A robot is a stack of **groups** (top to bottom). Each group rides one horizontal **beam**
whose height ``z`` is shared by all its arms; all beams ride one vertical guide. The arms of
a group sit on the beam left to right. Safety distances hold at every instant: ``d_x_m``
between neighbouring arms of a group, ``d_z_m`` between neighbouring beams (MODEL.md sec. 3).

The paper's robot (Sec. 2.1, Table 1) is :func:`paper_robot`. Other topologies (the 12-arm
apple robot the paper cites, say) are data: see ``robot/data/*.toml``.

Arm indices are global: group by group, left to right (Arm-1 = 0, ... Arm-4 = 3 on the
paper's robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.platform import DEFAULT_PLATFORM, Platform

MAX_ARMS = 256  # a description with more arms is refused (state arrays are sized by it)


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_name(what: str, value: object) -> None:
    if not isinstance(value, str) or not value.strip() or len(value) > 200:
        raise RobotDescriptionError(f"{what} name must be a non-empty string (at most 200 characters), got {value!r}")


def _finite_positive(name: str, value: float) -> None:
    if not _number(value) or not math.isfinite(value) or value <= 0:
        raise RobotDescriptionError(f"{name} must be a finite number > 0, got {value!r}; fix it in the robot file")


def _finite_nonneg(name: str, value: float) -> None:
    if not _number(value) or not math.isfinite(value) or value < 0:
        raise RobotDescriptionError(f"{name} must be a finite number >= 0, got {value!r}; fix it in the robot file")


def _finite(name: str, value: float) -> None:
    if not _number(value) or not math.isfinite(value):
        raise RobotDescriptionError(f"{name} must be a finite number, got {value!r}; fix it in the robot file")


@dataclass(frozen=True)
class Axis:
    """Limits of one Cartesian axis (Table 1 speeds; accelerations assumed, MODEL.md sec. 1)."""

    v_max_mps: float
    a_max_mps2: float = 1.0

    def __post_init__(self) -> None:
        _finite_positive("axis v_max_mps", self.v_max_mps)
        _finite_positive("axis a_max_mps2", self.a_max_mps2)


@dataclass(frozen=True)
class ArmSpec:
    """One arm on a beam: its horizontal reach ``[x_min_m, x_max_m]`` and ready position."""

    name: str
    x_min_m: float
    x_max_m: float
    home_x_m: float | None = None

    def __post_init__(self) -> None:
        _check_name("arm", self.name)
        _finite(f"{self.name}.x_min_m", self.x_min_m)
        _finite(f"{self.name}.x_max_m", self.x_max_m)
        if not self.x_min_m < self.x_max_m:
            raise RobotDescriptionError(
                f"{self.name}: empty horizontal reach [{self.x_min_m}, {self.x_max_m}]; x_min_m must be < x_max_m"
            )
        if self.home_x_m is not None:
            _finite(f"{self.name}.home_x_m", self.home_x_m)
            if not self.x_min_m <= self.home_x_m <= self.x_max_m:
                raise RobotDescriptionError(f"{self.name}: home_x_m {self.home_x_m} is outside its reach")

    @property
    def home_x(self) -> float:
        """Ready position along x (default: middle of the reach)."""
        return 0.5 * (self.x_min_m + self.x_max_m) if self.home_x_m is None else self.home_x_m


@dataclass(frozen=True)
class GroupSpec:
    """One group: a beam with its vertical reach ``[z_min_m, z_max_m]`` and its arms, left to right."""

    name: str
    z_min_m: float
    z_max_m: float
    arms: tuple[ArmSpec, ...]
    home_z_m: float | None = None

    def __post_init__(self) -> None:
        _check_name("group", self.name)
        if not isinstance(self.arms, (tuple, list)) or not all(isinstance(a, ArmSpec) for a in self.arms):
            raise RobotDescriptionError(f"group {self.name}: arms must be a list of arm tables ([[groups.arms]])")
        object.__setattr__(self, "arms", tuple(self.arms))
        if not self.arms:
            raise RobotDescriptionError(f"group {self.name} has no arms; give it at least one [[groups.arms]] entry")
        _finite(f"{self.name}.z_min_m", self.z_min_m)
        _finite(f"{self.name}.z_max_m", self.z_max_m)
        if not self.z_min_m < self.z_max_m:
            raise RobotDescriptionError(
                f"group {self.name}: empty vertical reach [{self.z_min_m}, {self.z_max_m}]; z_min_m must be < z_max_m"
            )
        if self.home_z_m is not None:
            _finite(f"{self.name}.home_z_m", self.home_z_m)
            if not self.z_min_m <= self.home_z_m <= self.z_max_m:
                raise RobotDescriptionError(f"group {self.name}: home_z_m {self.home_z_m} is outside its reach")

    @property
    def home_z(self) -> float:
        """Ready height of the beam (default: middle of the reach)."""
        return 0.5 * (self.z_min_m + self.z_max_m) if self.home_z_m is None else self.home_z_m


@dataclass(frozen=True)
class EnergyModel:
    """Assumed power figures (MODEL.md sec. 7): the paper gives only totals (Table 5).

    Energy = base power over the run + each axis's power while it moves + gripper power
    while grasping and placing. Defaults are sized so that a 25-fruit run of about 160 s
    costs about 80 Wh, as in Table 5.
    """

    base_power_w: float = 1600.0
    axis_x_power_w: float = 120.0
    axis_y_power_w: float = 60.0
    axis_z_power_w: float = 250.0
    gripper_power_w: float = 40.0

    def __post_init__(self) -> None:
        for name in ("base_power_w", "axis_x_power_w", "axis_y_power_w", "axis_z_power_w", "gripper_power_w"):
            _finite_nonneg(f"energy.{name}", getattr(self, name))


@dataclass(frozen=True)
class Robot:
    """An immutable, validated robot description.

    Attributes:
        name: Free-form name.
        groups: Groups from the top beam down to the bottom one.
        axis_x, axis_y, axis_z: Axis limits (x along the row, y extension, z vertical).
        d_x_m: Horizontal safety distance between neighbouring arms of a group.
        d_z_m: Vertical safety distance between neighbouring beams.
        y_min_m, y_max_m: Reachable fruit depth from the retracted gripper plane.
        t_grasp_s, t_place_s: Grasp and placement durations (Table 1).
        energy: Power figures for the energy estimate.
        platform: The vehicle along the row (``[platform]``, optional; row runs use
            :data:`harvestplan.robot.platform.DEFAULT_PLATFORM` when it is None). The
            stationary model ignores it.
    """

    name: str
    groups: tuple[GroupSpec, ...]
    axis_x: Axis = field(default_factory=lambda: Axis(0.25))
    axis_y: Axis = field(default_factory=lambda: Axis(0.10))
    axis_z: Axis = field(default_factory=lambda: Axis(0.30))
    d_x_m: float = 0.20
    d_z_m: float = 0.30
    y_min_m: float = 0.05
    y_max_m: float = 0.30
    t_grasp_s: float = 3.0
    t_place_s: float = 2.0
    energy: EnergyModel = field(default_factory=EnergyModel)
    platform: Platform | None = None

    def __post_init__(self) -> None:
        _check_name("robot", self.name)
        if not isinstance(self.groups, (tuple, list)) or not all(isinstance(g, GroupSpec) for g in self.groups):
            raise RobotDescriptionError("robot groups must be a list of group tables ([[groups]])")
        object.__setattr__(self, "groups", tuple(self.groups))
        if not self.groups:
            raise RobotDescriptionError("robot has no groups; give at least one [[groups]] entry")
        if sum(len(g.arms) for g in self.groups) > MAX_ARMS:
            raise RobotDescriptionError(f"robot has more than {MAX_ARMS} arms; that is the limit harvestplan supports")
        for ax in ("axis_x", "axis_y", "axis_z"):
            if not isinstance(getattr(self, ax), Axis):
                raise RobotDescriptionError(f"{ax} must be an Axis (a TOML table [axes.{ax[-1]}] with v_max_mps, a_max_mps2)")
        if not isinstance(self.energy, EnergyModel):
            raise RobotDescriptionError("energy must be an EnergyModel (a TOML table [energy])")
        _finite_nonneg("safety.d_x_m", self.d_x_m)
        _finite_nonneg("safety.d_z_m", self.d_z_m)
        _finite_nonneg("reach.y_min_m", self.y_min_m)
        _finite_positive("reach.y_max_m", self.y_max_m)
        if not self.y_min_m < self.y_max_m:
            raise RobotDescriptionError(f"empty depth reach [{self.y_min_m}, {self.y_max_m}]; y_min_m must be < y_max_m")
        _finite_nonneg("times.t_grasp_s", self.t_grasp_s)
        _finite_nonneg("times.t_place_s", self.t_place_s)
        names = [g.name for g in self.groups] + [a.name for g in self.groups for a in g.arms]
        if len(set(names)) != len(names):
            raise RobotDescriptionError("group and arm names must be unique")
        for g in self.groups:
            self._check_arm_order(g)
        self._check_group_order()

    def _check_arm_order(self, g: GroupSpec) -> None:
        for left, right in zip(g.arms, g.arms[1:]):
            if right.x_min_m < left.x_min_m + self.d_x_m - 1e-12 or right.x_max_m < left.x_max_m + self.d_x_m - 1e-12:
                raise RobotDescriptionError(
                    f"group {g.name}: arms {left.name} and {right.name} cannot keep the safety distance "
                    f"d_x_m={self.d_x_m}: the right arm's reach must be the left arm's shifted right by at least d_x_m "
                    "(reduce d_x_m or shift the reach ranges)"
                )
            if right.home_x < left.home_x + self.d_x_m - 1e-12:
                raise RobotDescriptionError(f"group {g.name}: home positions of {left.name} and {right.name} are closer than d_x_m")

    def _check_group_order(self) -> None:
        for upper, lower in zip(self.groups, self.groups[1:]):
            if upper.z_min_m < lower.z_min_m + self.d_z_m - 1e-12 or upper.z_max_m < lower.z_max_m + self.d_z_m - 1e-12:
                raise RobotDescriptionError(
                    f"beams {upper.name} and {lower.name} cannot keep the vertical safety distance d_z_m={self.d_z_m}: "
                    "list groups top to bottom, with each reach at least d_z_m above the next (reduce d_z_m or shift the ranges)"
                )
            if upper.home_z < lower.home_z + self.d_z_m - 1e-12:
                raise RobotDescriptionError(f"home heights of beams {upper.name} and {lower.name} are closer than d_z_m")

    # ----- derived views (read-only) -------------------------------------------------
    @property
    def platform_or_default(self) -> Platform:
        """The platform of the description, or the documented default when it has none."""
        return DEFAULT_PLATFORM if self.platform is None else self.platform

    @property
    def num_groups(self) -> int:
        """Number of groups (agents of the Markov game)."""
        return len(self.groups)

    @cached_property
    def arms(self) -> tuple[ArmSpec, ...]:
        """All arms, group by group, left to right (global arm index order)."""
        return tuple(a for g in self.groups for a in g.arms)

    @property
    def num_arms(self) -> int:
        """Total number of arms."""
        return len(self.arms)

    @cached_property
    def arm_group(self) -> np.ndarray:
        """Group index of every arm, shape ``[num_arms]``."""
        return np.array([gi for gi, g in enumerate(self.groups) for _ in g.arms], dtype=np.int64)

    @cached_property
    def group_arm_offsets(self) -> np.ndarray:
        """Arms of group ``g`` are ``offsets[g]:offsets[g + 1]``; shape ``[num_groups + 1]``."""
        return np.concatenate([[0], np.cumsum([len(g.arms) for g in self.groups])]).astype(np.int64)

    @property
    def max_arms_per_group(self) -> int:
        """The largest number of arms on one beam."""
        return max(len(g.arms) for g in self.groups)

    def workspace_bounds(self) -> np.ndarray:
        """Axis-aligned box of all reachable fruit positions, shape ``[3, 2]`` (min, max per axis)."""
        return np.array(
            [
                [min(a.x_min_m for a in self.arms), max(a.x_max_m for a in self.arms)],
                [self.y_min_m, self.y_max_m],
                [min(g.z_min_m for g in self.groups), max(g.z_max_m for g in self.groups)],
            ]
        )

    def reach_matrix(self, positions_m: np.ndarray) -> np.ndarray:
        """Which arm can reach which fruit.

        Args:
            positions_m: Fruit positions, shape ``[n, 3]``.

        Returns:
            Boolean array ``[n, num_arms]``.
        """
        p = np.asarray(positions_m, dtype=float).reshape(-1, 3)
        lo, hi = self._reach_box
        q = p[:, None, :]
        return np.asarray(((q >= lo) & (q <= hi)).all(axis=2))

    @cached_property
    def _reach_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Per arm, the lowest and highest reachable ``(x, y, z)`` with a 1e-9 m tolerance, ``[A, 3]`` each."""
        tol = 1e-9
        rows = [((a.x_min_m, self.y_min_m, g.z_min_m), (a.x_max_m, self.y_max_m, g.z_max_m))
                for g in self.groups for a in g.arms]
        lo = np.array([[v - tol for v in r[0]] for r in rows], dtype=float).reshape(-1, 3)
        hi = np.array([[v + tol for v in r[1]] for r in rows], dtype=float).reshape(-1, 3)
        return lo, hi

    def pick_time_s(self, start_x_m: float, start_z_m: float, fruit_m: np.ndarray) -> float:
        """Eq. 5: one uninterrupted pick from a retracted pose (approach, extend, grasp, retract, place)."""
        from harvestplan.robot.kinematics import axis_time

        fx, fy, fz = (float(v) for v in fruit_m)
        t_app = max(
            axis_time(fx - start_x_m, self.axis_x.v_max_mps, self.axis_x.a_max_mps2),
            axis_time(fz - start_z_m, self.axis_z.v_max_mps, self.axis_z.a_max_mps2),
        )
        t_ext = axis_time(fy, self.axis_y.v_max_mps, self.axis_y.a_max_mps2)
        return t_app + t_ext + self.t_grasp_s + t_ext + self.t_place_s

