"""Scene generators (kept apart from the dynamics, as in rl4co): uniform and clustered canopies.

The other named families (clumps, overlap, one-side, ...) are in :mod:`harvestplan.scene.families`.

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
from harvestplan.scene.families import FAMILY_NAMES, family
from harvestplan.scene.scene import Scene

GENERATORS = FAMILY_NAMES  # every named family (harvestplan.scene.families)


def _check_count(num_fruits: int) -> None:
    if not isinstance(num_fruits, (int, np.integer)) or num_fruits < 0:
        raise SceneError(f"number of fruits must be an integer >= 0, got {num_fruits!r}")


def uniform_scene(robot: Robot, num_fruits: int, rng: np.random.Generator) -> Scene:
    """Fruits uniformly distributed in the robot's workspace box."""
    _check_count(num_fruits)
    b = robot.workspace_bounds()
    pos = rng.uniform(b[:, 0], b[:, 1], size=(num_fruits, 3))
    return Scene(pos, name=f"uniform-{num_fruits}")


def clustered_scene(
    robot: Robot,
    num_fruits: int,
    rng: np.random.Generator,
    num_clusters: int | None = None,
    cluster_std_m: float = 0.08,
    background_fraction: float = 0.15,
) -> Scene:
    """An uneven canopy: clumps of fruit, sparse areas, and more fruit at some heights.

    Cluster centres are drawn with a height preference (a Beta(2, 2)-shaped density over the
    workspace height, so the middle of the canopy bears more fruit, as apple canopies do);
    cluster sizes are Dirichlet-distributed, so some clumps are large and some tiny; a
    ``background_fraction`` of fruits are scattered uniformly (the sparse areas).
    Positions are clipped into the workspace box.
    """
    _check_count(num_fruits)
    b = robot.workspace_bounds()
    k = num_clusters if num_clusters is not None else max(2, int(round(np.sqrt(max(num_fruits, 1)) / 1.5)))
    n_bg = int(round(background_fraction * num_fruits))
    n_cl = num_fruits - n_bg
    span = b[:, 1] - b[:, 0]
    centres = np.empty((k, 3))
    centres[:, 0] = rng.uniform(b[0, 0], b[0, 1], k)
    centres[:, 1] = rng.uniform(b[1, 0], b[1, 1], k)
    centres[:, 2] = b[2, 0] + span[2] * rng.beta(2.0, 2.0, k)
    weights = rng.dirichlet(np.full(k, 0.8))
    labels = rng.choice(k, size=n_cl, p=weights)
    scale = np.array([cluster_std_m, cluster_std_m * 0.5, cluster_std_m])
    pts = centres[labels] + rng.normal(0.0, 1.0, (n_cl, 3)) * scale
    bg = rng.uniform(b[:, 0], b[:, 1], size=(n_bg, 3))
    pos = np.clip(np.concatenate([pts, bg]), b[:, 0], b[:, 1])
    pos = pos[rng.permutation(num_fruits)]
    return Scene(pos, name=f"clustered-{num_fruits}")


def make_scene(robot: Robot, num_fruits: int, rng: np.random.Generator, kind: str = "uniform") -> Scene:
    """Dispatch to a scene family by name (:data:`GENERATORS`, see :mod:`harvestplan.scene.families`)."""
    if kind not in GENERATORS:
        raise SceneError(f"unknown scene generator {kind!r}; choose one of {list(GENERATORS)}")
    _check_count(num_fruits)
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
