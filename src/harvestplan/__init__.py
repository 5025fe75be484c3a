"""harvestplan: task planning for multi-arm harvesting robots.

Data flows one way: a robot description and a fruit scene go into the simulator, a planner
sends it decisions, and the simulator's trace gives the metrics, tables and plots.

Reference: Xie et al., "Dynamic Task Planning for Multi-Arm Harvesting Robots Under Multiple
Constraints Using Deep Reinforcement Learning", Horticulturae 2025, 11(1), 88.
"""

from __future__ import annotations

from harvestplan.errors import (
    HarvestPlanError,
    InvalidDecisionError,
    PolicyFileError,
    RobotDescriptionError,
    SceneError,
)
from harvestplan.robot.description import Robot
from harvestplan.robot.io import paper_robot
from harvestplan.scene.scene import Scene

__all__ = [
    "HarvestPlanError",
    "InvalidDecisionError",
    "PolicyFileError",
    "Robot",
    "RobotDescriptionError",
    "Scene",
    "SceneError",
    "paper_robot",
]
__version__ = "0.1.0"
