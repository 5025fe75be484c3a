"""Generated robot descriptions for design studies: G groups (beams) x k arms per beam.

The paper's robot has 2 beams of 2 arms; designers ask what 8 or 12 arms should look like
(Zhu and Vougioukas, arXiv 2505.10028, study throughput against the number of arms). A
:func:`cartesian_layout` keeps the paper's per-arm geometry and stacks it:

* along x, a beam carries ``k`` arms, each reaching 1.0 m (as the paper's arms), spread so
  the beam covers ``0.6 k`` m (1.2 m for two arms, the paper's window); neighbouring arms'
  reaches are shifted by ``(0.6 k - 1.0) / (k - 1)`` >= d_x;
* along z, ``G`` beams share one canopy band ``[z_min_m, z_max_m]``; neighbouring beams'
  reaches overlap by up to 0.4 m (the paper's overlapping zone) and are shifted by at least d_z.

Everything else (axis limits, safety distances, times, the platform) is a keyword; the
result validates like any robot file and :func:`harvestplan.robot.io.save_robot` writes it.
"""

from __future__ import annotations

from harvestplan.errors import RobotDescriptionError
from harvestplan.robot.description import ArmSpec, Axis, EnergyModel, GroupSpec, Robot
from harvestplan.robot.platform import Platform

ARM_REACH_M = 1.0
BEAM_PER_ARM_M = 0.6
BEAM_OVERLAP_M = 0.4


def _beam_ranges(num_groups: int, z_min_m: float, z_max_m: float, d_z_m: float) -> list[tuple[float, float]]:
    span = z_max_m - z_min_m
    if num_groups == 1:
        return [(z_min_m, z_max_m)]
    overlap = min(BEAM_OVERLAP_M, span - num_groups * d_z_m)
    if overlap < 0:
        raise RobotDescriptionError(f"{num_groups} beams cannot keep d_z_m={d_z_m} within a {span:.2f} m band; "
                                    "use fewer groups, a smaller d_z_m or a taller band")
    shift = (span - overlap) / num_groups
    height = shift + overlap
    tops = [z_max_m - i * shift for i in range(num_groups)]
    return [(round(t - height, 6), round(t, 6)) for t in tops]


def _arm_ranges(arms_per_group: int, d_x_m: float) -> list[tuple[float, float]]:
    if arms_per_group == 1:
        return [(0.0, ARM_REACH_M)]
    beam = BEAM_PER_ARM_M * arms_per_group
    shift = (beam - ARM_REACH_M) / (arms_per_group - 1)
    if shift < d_x_m - 1e-12:
        raise RobotDescriptionError(f"{arms_per_group} arms on a {beam:.2f} m beam cannot keep d_x_m={d_x_m}; "
                                    "use fewer arms per group or a smaller d_x_m")
    return [(round(i * shift, 6), round(i * shift + ARM_REACH_M, 6)) for i in range(arms_per_group)]


def cartesian_layout(num_groups: int, arms_per_group: int, *, v_x_mps: float = 0.25, v_y_mps: float = 0.10,
                     v_z_mps: float = 0.30, d_x_m: float = 0.20, d_z_m: float = 0.30, z_min_m: float = 0.0,
                     z_max_m: float = 2.6, platform: Platform | None = None, name: str | None = None) -> Robot:
    """A robot of ``num_groups`` beams with ``arms_per_group`` arms each (see the module docstring).

    Defaults are the paper's (Table 1 speeds, MODEL.md sec. 3 safety distances), with the
    canopy band 0-2.6 m, which covers the default orchard row (``scene.row.Canopy``).
    """
    if num_groups < 1 or arms_per_group < 1:
        raise RobotDescriptionError("a layout needs at least one group and one arm per group")
    arms = _arm_ranges(arms_per_group, d_x_m)
    groups = []
    for gi, (zlo, zhi) in enumerate(_beam_ranges(num_groups, z_min_m, z_max_m, d_z_m)):
        specs = tuple(ArmSpec(f"Arm-{gi * arms_per_group + ai + 1}", lo, hi) for ai, (lo, hi) in enumerate(arms))
        groups.append(GroupSpec(f"G{gi + 1}", zlo, zhi, specs))
    label = name or f"{num_groups}x{arms_per_group}"
    base = EnergyModel()
    energy = EnergyModel(base_power_w=base.base_power_w * max(1.0, num_groups * arms_per_group / 4))
    return Robot(label, tuple(groups), Axis(v_x_mps), Axis(v_y_mps), Axis(v_z_mps), d_x_m, d_z_m,
                 energy=energy, platform=platform)
