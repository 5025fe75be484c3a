"""harvestplan: task planning for multi-arm harvesting robots.

Data flows one way: a robot description and a fruit scene go into the simulator, a planner
sends it decisions, and the simulator's trace gives the metrics, tables and plots.

The names a script needs are here (docs/api.md is the tour)::

    import harvestplan as hp
    sol = hp.solve(hp.load_robot("paper"), hp.load_scene("scene.csv"), planner="greedy", seed=0)
    sol.save("plan.json")

Deep module paths are for contributors. Importing the package loads only NumPy and registers
the Gymnasium id ``harvestplan/MultiArmHarvest-v0`` (when gymnasium is installed); everything
else loads on first use.

Reference: Xie et al., "Dynamic Task Planning for Multi-Arm Harvesting Robots Under Multiple
Constraints Using Deep Reinforcement Learning", Horticulturae 2025, 11(1), 88.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from harvestplan._version import __version__
from harvestplan.envs import ENV_ID, register_envs
from harvestplan.errors import (
    ConfigError,
    FruitCapacityError,
    HarvestPlanError,
    InvalidDecisionError,
    MissingExtraError,
    PlanError,
    PolicyFileError,
    RobotDescriptionError,
    SceneError,
)
from harvestplan.robot.description import Robot
from harvestplan.robot.io import paper_robot
from harvestplan.scene.scene import Scene

if TYPE_CHECKING:
    from harvestplan.export.plan_file import read_plan
    from harvestplan.planners.registry import available_planners, get_planner, planner_info, register_planner
    from harvestplan.robot.io import load_robot, save_robot
    from harvestplan.scene.io import load_scene, save_scene
    from harvestplan.sim.metrics import SimResult
    from harvestplan.sim.plan import Plan
    from harvestplan.sim.simulator import Simulator
    from harvestplan.solver import Solution, make_scene, simulate, solve

# name -> module it lives in, imported on first access (PEP 562) so `import harvestplan` stays light
_LAZY = {
    "solve": "harvestplan.solver", "simulate": "harvestplan.solver", "Solution": "harvestplan.solver",
    "load_robot": "harvestplan.robot.io", "save_robot": "harvestplan.robot.io",
    "load_scene": "harvestplan.scene.io", "save_scene": "harvestplan.scene.io",
    "make_scene": "harvestplan.solver",
    "read_plan": "harvestplan.export.plan_file",
    "available_planners": "harvestplan.planners.registry", "get_planner": "harvestplan.planners.registry",
    "planner_info": "harvestplan.planners.registry", "register_planner": "harvestplan.planners.registry",
    "Simulator": "harvestplan.sim.simulator", "SimResult": "harvestplan.sim.metrics", "Plan": "harvestplan.sim.plan",
}

__all__ = [
    "ENV_ID", "ConfigError", "FruitCapacityError", "HarvestPlanError", "InvalidDecisionError", "MissingExtraError",
    "PlanError", "PolicyFileError", "Robot", "RobotDescriptionError", "Scene", "SceneError", "__version__",
    "paper_robot", *sorted(_LAZY),
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'harvestplan' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)


register_envs()
