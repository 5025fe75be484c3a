"""The package's small error hierarchy.

Every error raised for bad user input derives from :class:`HarvestPlanError`, so the CLI can
turn it into one line and exit code 2. Messages say what is wrong and how to fix it.
"""

from __future__ import annotations


class HarvestPlanError(Exception):
    """Base class of every error harvestplan raises for bad input."""


class RobotDescriptionError(HarvestPlanError, ValueError):
    """A robot description is malformed or physically impossible."""


class SceneError(HarvestPlanError, ValueError):
    """A fruit scene is malformed (bad file, NaN or infinite coordinates, wrong shape)."""


class PlanError(HarvestPlanError, ValueError):
    """A plan file is malformed or does not fit the scene and robot it is run on."""


class InvalidDecisionError(HarvestPlanError, ValueError):
    """A decision names a group, arm or fruit that does not exist."""


class PolicyFileError(HarvestPlanError, ValueError):
    """A policy checkpoint is corrupt or does not match the robot or the fruit capacity."""


class ConfigError(HarvestPlanError, ValueError):
    """A configuration file (training, experiments) is malformed."""


class FruitCapacityError(HarvestPlanError, ValueError):
    """A scene has more fruits than a fixed-size model (the Markov game's ``n_max``) can hold."""


class SessionError(HarvestPlanError, ValueError):
    """An online session got an event it cannot apply (unknown fruit, unreported attempt, bad time)."""
class MissingExtraError(HarvestPlanError, ImportError):
    """An optional feature's dependencies are not installed; the message names the extra to install."""
