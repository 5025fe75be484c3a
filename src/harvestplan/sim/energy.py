"""A motion-visible energy model (issue 12, Table 5): per-axis work with acceleration, from the trace.

The default estimate (``SimResult.energy_wh``, :class:`harvestplan.robot.description.EnergyModel`)
charges a 1600 W base power over the makespan, so about 86 % of it follows the makespan and
the planners' motion barely shows. This model is an *assumption* (docs/model.md, "Energy"),
built so that motion is visible: for every rest-to-rest trapezoidal move of the trace
(:class:`harvestplan.sim.trace.Move`; picks and avoidance pushes alike) of distance ``d`` on
an axis with limits ``v_max``, ``a_max`` and moving mass ``m``::

    v_peak = min(v_max, sqrt(a_max * d))             # the move's top speed
    E_move = (m * v_peak**2                          # accelerate to v_peak and brake again,
              + F_friction * d                       #   no regeneration
              + m * g * max(dz, 0)                   # lifting (z only); lowering recovers nothing
             ) / efficiency

plus a small standby power over the makespan (controllers, cameras), a holding power per
beam (the z servos hold the beams against gravity) and the gripper's power while grasping
and placing. Only timings come from the simulator (the trace); nothing is re-simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harvestplan.sim.trace import Trace

G_MPS2 = 9.81


@dataclass(frozen=True)
class MotionEnergyModel:
    """Assumed masses, friction forces and powers (docs/model.md); none is from the paper.

    Attributes:
        mass_x_kg, mass_y_kg, mass_z_kg: Moving mass of an arm's x carriage (with its y axis
            and gripper), of the y extension (with the gripper), of a beam (with its arms).
        friction_x_n, friction_y_n, friction_z_n: Coulomb friction of each axis's guide.
        efficiency: Motor and drive efficiency (mechanical work / electrical energy).
        standby_power_w: Controllers and sensors, over the makespan.
        hold_z_power_w: Per beam, holding it against gravity, over the makespan.
        gripper_power_w: While grasping and placing.
    """

    mass_x_kg: float = 12.0
    mass_y_kg: float = 5.0
    mass_z_kg: float = 60.0
    friction_x_n: float = 30.0
    friction_y_n: float = 15.0
    friction_z_n: float = 40.0
    efficiency: float = 0.6
    standby_power_w: float = 150.0
    hold_z_power_w: float = 40.0
    gripper_power_w: float = 40.0

    def move_j(self, axis: str, from_m: float, to_m: float, v_max: float, a_max: float) -> float:
        """Electrical energy of one move (module docstring), joules."""
        d = abs(to_m - from_m)
        if d <= 0.0:
            return 0.0
        m = {"x": self.mass_x_kg, "y": self.mass_y_kg, "z": self.mass_z_kg}[axis]
        f = {"x": self.friction_x_n, "y": self.friction_y_n, "z": self.friction_z_n}[axis]
        v_peak = min(v_max, math.sqrt(a_max * d))
        lift = m * G_MPS2 * max(to_m - from_m, 0.0) if axis == "z" else 0.0
        return (m * v_peak * v_peak + f * d + lift) / self.efficiency


def motion_energy(trace: Trace, makespan_s: float, model: MotionEnergyModel | None = None) -> dict[str, float]:
    """Energy split of a run (Wh): ``x``, ``y``, ``z`` motion, ``motion`` (their sum), ``static``, ``total``."""
    model = MotionEnergyModel() if model is None else model
    axes = {"x": 0.0, "y": 0.0, "z": 0.0}
    for mv in trace.moves:
        v, a = trace.axis_limits["xyz".index(mv.axis)]
        axes[mv.axis] += model.move_j(mv.axis, mv.from_m, mv.to_m, v, a)
    gripper_s = sum(s.duration_s for s in trace.segments if s.kind in ("grasp", "place"))
    static_j = (model.standby_power_w + model.hold_z_power_w * trace.num_groups) * makespan_s \
        + model.gripper_power_w * gripper_s
    out = {k: v / 3600.0 for k, v in axes.items()}
    out["motion"] = sum(axes.values()) / 3600.0
    out["static"] = static_j / 3600.0
    out["total"] = out["motion"] + out["static"]
    return out
