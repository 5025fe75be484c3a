"""Scene generation (kept apart from the dynamics, as in rl4co): families by name, dynamics, redraw.

The layouts themselves (uniform, clustered, clumps, overlap, ...) are the families of
:mod:`harvestplan.scene.families`; :func:`make_scene` picks one by name, and ``uniform_scene``
and ``clustered_scene`` are re-exported here. :func:`draw_reachable` is the one redraw rule.

Every generator takes an explicit :class:`numpy.random.Generator`; the same seed gives the
same scene. Dynamic properties (retries, drops, new detections, position noise) are added by
the ``with_*`` functions, so a static and a dynamic scene can share one layout, as the
paper's Table 3 does ("the same distributions but with fruits that could require up to two
attempts").
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from harvestplan.errors import SceneError
from harvestplan.robot.description import Robot
from harvestplan.scene.families import FAMILY_NAMES, check_count, clustered_scene, family, uniform_scene
from harvestplan.scene.scene import Scene

GENERATORS = FAMILY_NAMES  # every named family (harvestplan.scene.families)
__all__ = ["GENERATORS", "MAX_DRAWS", "clustered_scene", "draw_reachable", "make_scene", "uniform_scene", "with_drops",
           "with_new_detections", "with_position_noise", "with_retries", "with_success_probability"]


def make_scene(robot: Robot, num_fruits: int, rng: np.random.Generator, kind: str = "uniform") -> Scene:
    """Dispatch to a scene family by name (:data:`GENERATORS`, see :mod:`harvestplan.scene.families`)."""
    if kind not in GENERATORS:
        raise SceneError(f"unknown scene generator {kind!r}; choose one of {list(GENERATORS)}")
    check_count(num_fruits)
    return family(kind)[0](robot, int(num_fruits), rng)


def with_retries(scene: Scene, rng: np.random.Generator, p_two_attempts: float = 0.2) -> Scene:
    """The paper's dynamic scene (Sec. 4.2.2): each fruit needs 2 attempts with probability ``p``."""
    if not 0.0 <= p_two_attempts <= 1.0:
        raise SceneError("p_two_attempts must be in [0, 1]")
    need = np.where(rng.random(scene.num_fruits) < p_two_attempts, 2, 1)
    return scene.with_(attempts_needed=need)


def with_success_probability(
    scene: Scene, rng: np.random.Generator, p_success: float, max_attempts: int = 10
) -> Scene:
    """Each attempt succeeds independently with ``p_success``: attempts needed ~ Geometric.

    A fruit that would need more than ``max_attempts`` is capped there (a bounded scene).
    """
    if not 0.0 < p_success <= 1.0:
        raise SceneError("p_success must be in (0, 1]")
    need = np.minimum(rng.geometric(p_success, scene.num_fruits), max_attempts)
    return scene.with_(attempts_needed=need)


def with_drops(scene: Scene, rng: np.random.Generator, p_drop: float) -> Scene:
    """Each failed attempt drops its fruit (status invalid) with probability ``p_drop``."""
    if not 0.0 <= p_drop <= 1.0:
        raise SceneError("p_drop must be in [0, 1]")
    drop = np.zeros(scene.num_fruits, dtype=np.int64)
    for i, need in enumerate(scene.attempts_needed):
        for attempt in range(1, int(need)):
            if rng.random() < p_drop:
                drop[i] = attempt
                break
    return scene.with_(drop_attempt=drop)


def with_new_detections(
    scene: Scene, rng: np.random.Generator, fraction: float, horizon_s: float
) -> Scene:
    """A ``fraction`` of fruits is only detected during the run, at uniform times in ``[0, horizon_s]``."""
    if not 0.0 <= fraction <= 1.0 or horizon_s < 0:
        raise SceneError("fraction must be in [0, 1] and horizon_s >= 0")
    late = rng.random(scene.num_fruits) < fraction
    appear = np.where(late, rng.uniform(0.0, horizon_s, scene.num_fruits), 0.0)
    return scene.with_(appear_time_s=appear)


def with_position_noise(scene: Scene, rng: np.random.Generator, sigma_m: float) -> Scene:
    """Planners see positions with Gaussian noise of ``sigma_m`` per axis; the robot meets the true ones."""
    if sigma_m < 0:
        raise SceneError("sigma_m must be >= 0")
    obs = scene.positions_m + rng.normal(0.0, sigma_m, scene.positions_m.shape)
    return scene.with_(observed_m=obs)


MAX_DRAWS = 100  # scenes drawn in a row before a generator is declared unable to feed the robot


def draw_reachable(robot: Robot, draw: Callable[[], Scene], *, max_draws: int = MAX_DRAWS) -> Scene:
    """The first scene from ``draw()`` with a fruit some arm of ``robot`` reaches (the one redraw rule).

    Raises:
        SceneError: ``max_draws`` scenes in a row had no reachable fruit.
    """
    for _ in range(max_draws):
        scene = draw()
        if robot.reach_matrix(scene.positions_m).any():
            return scene
    raise SceneError(f"{max_draws} generated scenes in a row had no fruit any arm can reach; "
                     "check the generator against the robot's reach")
