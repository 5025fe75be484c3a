"""The training curriculum (Sec. 4.1.2) and the env wrapper the learned planners train in.

:class:`StageSampler` draws the episode scenes of one curriculum stage:

* ``fixed``: one layout (``max_fruits`` fruits, drawn once from the run's seed) at every reset;
* ``counts``: that same layout, a random subset of a random count in
  ``[min_fruits, max_fruits]`` at every reset (the paper's "varying target numbers");
* ``random``: a new layout and a new count at every reset;
* ``layouts``: one of ``num_layouts`` fixed layouts (counts spread over the range) at every reset.

:class:`LearningEnv` wraps :class:`harvestplan.game.MultiArmHarvestEnv` (which still owns
the dynamics, the reward and the masks): it hands the env its scene at every reset, and
replaces the observation with the one of :mod:`harvestplan.learning.features` (exact
per-(fruit, arm) timings from the simulator), which the planner computes the same way at
inference. Training scenes come from the run's seed; evaluation and benchmark scenes use
disjoint seed ranges (:func:`held_out_scenes`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from harvestplan import seeds
from harvestplan.game.env import MultiArmHarvestEnv
from harvestplan.learning.config import StageConfig
from harvestplan.learning.features import ObservationEncoder
from harvestplan.robot.description import Robot
from harvestplan.scene.generators import draw_reachable, make_scene, with_retries
from harvestplan.scene.scene import Scene


def fixed_layout(robot: Robot, num_fruits: int, seed: int) -> Scene:
    """The curriculum's fixed layout (stages ``fixed`` and ``counts``): uniform, from ``seed``."""
    return make_scene(robot, num_fruits, seeds.fixed_layout_rng(seed), "uniform")


def held_out_scenes(robot: Robot, num_fruits: int, count: int, *, first_seed: int, dynamic: bool = False,
                    kind: str = "uniform", p_two_attempts: float = 0.2) -> list[Scene]:
    """Seeded scenes for evaluation: scene ``i`` comes from ``default_rng(first_seed + i)``.

    Training never draws from these seeds (it uses ``default_rng([seed, ...])`` streams), so
    the layouts are unseen. The dynamic version shares the static layout (Table 3) and
    draws the retries from a second stream.
    """
    out = []
    for i in range(count):
        rng = seeds.held_out_rng(first_seed, i)
        sc = make_scene(robot, num_fruits, rng, kind)
        if dynamic:
            sc = with_retries(sc, seeds.retries_rng(first_seed + i), p_two_attempts)
        out.append(sc.with_(name=f"{kind}-{num_fruits}-seed{first_seed + i}{'-dyn' if dynamic else ''}"))
    return out


class StageSampler:
    """Draws the scenes of one curriculum stage (see the module docstring).

    Args:
        robot: Robot description.
        stage: The stage.
        layout_seed: Seed of the fixed layout (the run's seed).
    """

    def __init__(self, robot: Robot, stage: StageConfig, layout_seed: int) -> None:
        self.robot, self.stage = robot, stage
        self.base = fixed_layout(robot, stage.max_fruits, layout_seed) if stage.mode in ("fixed", "counts") else None
        counts = np.linspace(stage.min_fruits, stage.max_fruits, max(stage.num_layouts, 1)).round().astype(int)
        self.layouts = [fixed_layout(robot, int(n), layout_seed * 1000 + 101 + k) for k, n in enumerate(counts)] \
            if stage.mode == "layouts" else []

    def _fixed(self) -> Scene:
        """The fixed layout of the ``fixed`` and ``counts`` modes."""
        if self.base is None:
            raise ValueError(f"stage mode {self.stage.mode!r} has no fixed layout")
        return self.base

    def draw(self, rng: np.random.Generator) -> Scene:
        """One episode's scene."""
        st = self.stage
        if st.mode == "layouts":
            scene = self.layouts[int(rng.integers(len(self.layouts)))]
        elif st.mode == "fixed":
            scene = self._fixed()
        else:
            n = int(rng.integers(st.min_fruits, st.max_fruits + 1))
            if st.mode == "counts":
                base = self._fixed()
                idx = rng.choice(base.num_fruits, size=n, replace=False)
                scene = Scene(base.positions_m[idx], name=f"fixed-subset-{n}")
            else:
                kinds = st.families or (("uniform", "clustered") if st.scene_kind == "mixed" else (st.scene_kind,))
                kind = kinds[int(rng.integers(len(kinds)))] if len(kinds) > 1 else kinds[0]
                scene = make_scene(self.robot, n, rng, kind)
        if st.p_two_attempts > 0:
            scene = with_retries(scene, rng, st.p_two_attempts)
        return scene


class LearningEnv(gym.ObservationWrapper):
    """MultiArmHarvestEnv with curriculum scenes and the learned planners' observation.

    Args:
        robot: Robot description.
        n_max: Fruit capacity.
        stage: The first curriculum stage.
        seed: Seed of this env's scene stream (each vectorised copy gets its own).
        layout_seed: Seed of the curriculum's fixed layout (shared by all copies).
        reward_scale: Factor on the env's reward (see ``PPOConfig.reward_scale``).
        observation: ``features`` (the default) or ``game``: the wrapped env's own faithful
            S_k (the paper's state, Sec. 3.2.1) passes through unchanged.

    A Gymnasium observation wrapper: :meth:`observation` replaces the game's observation by
    ``ObservationEncoder(robot, n_max).encode`` of the same state (or, with ``observation="game"``,
    passes the game's own through); actions, ``info`` and :meth:`action_masks` are the wrapped
    env's, the reward is the env's times ``reward_scale``.
    """

    def __init__(self, robot: Robot, n_max: int, stage: StageConfig, *, seed: int, layout_seed: int,
                 reward_scale: float = 1.0, observation: str = "features") -> None:
        super().__init__(MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max)))
        self.robot, self.layout_seed, self.reward_scale = robot, layout_seed, float(reward_scale)
        self.encoder = ObservationEncoder(robot, n_max) if observation == "features" else None
        if self.encoder is not None:
            self.observation_space = spaces.Box(-np.inf, np.inf, (self.encoder.layout.obs_dim,), np.float32)
        self._rng = seeds.curriculum_rng(layout_seed, seed)
        self.set_stage(stage)

    def set_stage(self, stage: StageConfig) -> None:
        """Switch the curriculum stage (takes effect at the next reset)."""
        self.sampler = StageSampler(self.robot, stage, self.layout_seed)

    def reseed(self, seed: int) -> None:
        """Restart this env's scene stream (used when a run resumes, so scenes are not replayed)."""
        self._rng = seeds.curriculum_rng(self.layout_seed, seed)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """The learned planners' observation of the wrapped env's current state (``observation`` is the game's)."""
        if self.encoder is None:
            return observation
        env = self.game
        return self.encoder.encode(env.simulator, env.scene.observed_m)

    @property
    def game(self) -> MultiArmHarvestEnv:
        """The wrapped Markov game env."""
        env = self.env.unwrapped
        if not isinstance(env, MultiArmHarvestEnv):
            raise TypeError(f"LearningEnv wraps {type(env).__name__}, not MultiArmHarvestEnv")
        return env

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """A new episode on the next curriculum scene (``seed`` restarts this env's scene stream)."""
        if seed is not None:
            self.reseed(seed)
        opts = dict(options or {})
        opts.setdefault("scene", self._draw())
        return super().reset(options=opts)

    def _draw(self) -> Scene:
        return draw_reachable(self.robot, lambda: self.sampler.draw(self._rng))

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, r, term, trunc, info = super().step(action)
        return obs, float(r) * self.reward_scale, term, trunc, info

    def action_masks(self) -> np.ndarray:
        """The wrapped env's joint action mask ``[n_max * max_arms]``."""
        return self.game.action_masks()
