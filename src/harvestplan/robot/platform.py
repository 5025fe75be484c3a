"""The mobile platform that carries the arms along the orchard row (issue 16).

The paper's robot works one stationary workspace; a harvester drives along the row. The
platform is part of the robot description (TOML ``[platform]``), optional: a robot without
one behaves exactly as before, and row runs use :data:`DEFAULT_PLATFORM`.

The platform moves along the base frame's x axis (the row), rest to rest on the same
trapezoidal profile as every other axis (corrected eq. 3, :func:`harvestplan.robot.kinematics.axis_time`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harvestplan.errors import RobotDescriptionError

PLATFORM_AXES = ("x",)


@dataclass(frozen=True)
class Platform:
    """The vehicle under the arms.

    Attributes:
        axis: Base-frame axis along the row (only ``"x"``: the base frame's x is the row).
        v_max_mps: Maximum driving speed (assumed default 0.5 m/s; orchard platforms drive
            at walking pace).
        a_max_mps2: Maximum acceleration and braking (assumed default 0.5 m/s^2).
    """

    axis: str = "x"
    v_max_mps: float = 0.5
    a_max_mps2: float = 0.5

    def __post_init__(self) -> None:
        if self.axis not in PLATFORM_AXES:
            raise RobotDescriptionError(f"[platform] axis must be one of {list(PLATFORM_AXES)} (the row), got {self.axis!r}")
        for name in ("v_max_mps", "a_max_mps2"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise RobotDescriptionError(f"[platform] {name} must be a finite number > 0, got {value!r}; fix it in the robot file")

    def move_time_s(self, dist_m: float) -> float:
        """Duration of one rest-to-rest advance of ``dist_m`` (corrected eq. 3)."""
        from harvestplan.robot.kinematics import axis_time

        return float(axis_time(float(dist_m), self.v_max_mps, self.a_max_mps2))


DEFAULT_PLATFORM = Platform()
