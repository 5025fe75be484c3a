"""Where an episode's scene comes from: a fixed scene, or a generator with a fixed or random count.

Kept apart from the dynamics (as rl4co keeps its generators): the environment asks a
:class:`SceneSource` for a scene at every reset, passing its own ``np_random``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harvestplan.errors import ConfigError, FruitCapacityError
from harvestplan.robot.description import Robot
from harvestplan.scene.generators import GENERATORS, make_scene, with_retries
from harvestplan.scene.scene import Scene


@dataclass(frozen=True, eq=False)
class SceneSource:
    """A recipe for episode scenes.

    Attributes:
        scene: A fixed scene used at every reset (``num_fruits`` and ``generator`` are then
            ignored), or ``None`` to generate one.
        num_fruits: Fruit count of generated scenes: one count, or an inclusive range
            ``(lo, hi)`` drawn uniformly at each reset.
        generator: ``"uniform"`` or ``"clustered"`` (:mod:`harvestplan.scene.generators`).
        dynamic: The paper's dynamic setting (Sec. 4.2.2): at each reset, every fruit needs
            two attempts with probability ``p_two_attempts`` (hidden from the observation).
        p_two_attempts: See ``dynamic``.
    """

    scene: Scene | None = None
    num_fruits: int | tuple[int, int] = 25
    generator: str = "uniform"
    dynamic: bool = False
    p_two_attempts: float = 0.2

    def __post_init__(self) -> None:
        lo, hi = self.count_range
        if lo < 1 or hi < lo:
            raise ConfigError(f"num_fruits must be an integer >= 1 or a range (lo, hi) with 1 <= lo <= hi, "
                              f"got {self.num_fruits!r}")
        if self.generator not in GENERATORS:
            raise ConfigError(f"unknown scene generator {self.generator!r}; choose one of {list(GENERATORS)}")
        if not 0.0 <= self.p_two_attempts <= 1.0:
            raise ConfigError(f"p_two_attempts must be in [0, 1], got {self.p_two_attempts}")

    @property
    def count_range(self) -> tuple[int, int]:
        """Inclusive range of fruit counts this source produces."""
        if self.scene is not None:
            return self.scene.num_fruits, self.scene.num_fruits
        c = self.num_fruits
        if isinstance(c, (int, np.integer)):
            return int(c), int(c)
        try:
            lo, hi = c
        except (TypeError, ValueError):
            raise ConfigError(f"num_fruits must be an integer or a pair (lo, hi), got {c!r}") from None
        return int(lo), int(hi)

    @property
    def is_fixed(self) -> bool:
        """Every reset gives the same scene (a fixed, static scene)."""
        return self.scene is not None and not self.dynamic

    def check_capacity(self, n_max: int) -> None:
        """Raise :class:`FruitCapacityError` when a scene could have more than ``n_max`` fruits."""
        hi = self.count_range[1]
        if hi > n_max:
            raise FruitCapacityError(
                f"scenes may have up to {hi} fruits but the environment holds at most n_max={n_max}; "
                "raise n_max or lower num_fruits"
            )

    def draw(self, robot: Robot, rng: np.random.Generator) -> Scene:
        """One episode's scene, drawn with ``rng``."""
        if self.scene is not None:
            scene = self.scene
        else:
            lo, hi = self.count_range
            n = int(rng.integers(lo, hi + 1)) if hi > lo else lo
            scene = make_scene(robot, n, rng, self.generator)
        if self.dynamic:
            scene = with_retries(scene, rng, self.p_two_attempts)
        return scene
