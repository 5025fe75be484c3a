"""The Markov game of Sec. 3.2 as a Gymnasium environment for centralized training (CTCE)."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np

from harvestplan.errors import HarvestPlanError, InvalidDecisionError
from harvestplan.game.actions import ActionCodec
from harvestplan.game.observation import ObservationBuilder, ObsLayout
from harvestplan.game.reward import RewardConfig, step_reward
from harvestplan.game.scene_source import SceneSource
from harvestplan.robot.description import Robot
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import draw_reachable
from harvestplan.scene.scene import Scene
from harvestplan.sim import state as ks
from harvestplan.sim.metrics import SimResult
from harvestplan.sim.simulator import K_MAX, Simulator, StepOutcome


def _metrics_dict(result: SimResult) -> dict[str, Any]:
    """``result.to_dict()`` without its deep copy (the fields are fresh, immutable or owned here)."""
    return {f.name: getattr(result, f.name) for f in fields(result) if f.name != "trace"}


class MultiArmHarvestEnv(gym.Env):
    """Fruit picking with a multi-arm robot: one decision per step for the waiting group.

    ## Description

    The task planning problem of Xie et al. (Horticulturae 2025, Sec. 3.2). A robot with
    groups of arms on shared beams (two groups of two on the paper's robot) picks the fruits
    of a scene. Whenever a group is free to take a new assignment (Algorithm 1; on a tie the
    upper group first), the agent chooses a fruit and an arm of that group. A single
    centralized policy decides for whichever group waits (centralized training and
    execution, Sec. 4.1.2). All timing, waiting, avoidance and picking failures come from
    :class:`harvestplan.sim.simulator.Simulator`. The aim is a short makespan.

    ## Action Space

    ``Discrete(n_max * M)`` (default, ``action_form="flat"``), ``action = fruit * M +
    arm_local`` with ``M`` the most arms on one beam and ``arm_local`` the arm's index in the
    deciding group (0 = left). ``action_form="multi"`` gives the paper's two-component
    ``MultiDiscrete([n_max, M])``. :meth:`action_masks` gives the valid actions (for
    sb3-contrib's MaskablePPO); an invalid action is a pass (no change, one step used).

    ## Observation Space

    A flat ``Box(0, high, (n_max*F + G*U + G,), float32)``; :attr:`obs_layout` slices it.
    Full feature order: :mod:`harvestplan.game.observation` and docs/game.md.

    | Block            | Shape          | Content                                                |
    |------------------|----------------|--------------------------------------------------------|
    | fruits           | ``n_max x F``  | x, y, z (normalised), status w / (2A+1), status one-hot |
    |                  |                | [+ reach per arm, time-to-reach per arm, in flight]    |
    | groups           | ``G x U``      | previous target, its arm (one-hot), operational time   |
    |                  |                | [+ beam z, time to free, arms' x and time to available]|
    | deciding group   | ``G``          | one-hot of the group that decides (all 0 when done)    |

    Padding rows (scenes with fewer than ``n_max`` fruits) have status invalid.

    ## Rewards

    Eq. 6-7 with the scales of :class:`harvestplan.game.reward.RewardConfig`: by default
    ``-0.1`` per second of makespan growth (split into AEG, RP and idle), ``+0.05`` for a
    fruit's first attempt, ``-0.05`` per second waited on another group, ``+100`` when
    every target is harvested, ``-50`` at ``k_max``. ``info`` carries every term.

    ## Starting State

    A scene from the scene source (fixed, or generated with ``self.np_random``), every
    reachable fruit unvisited, arms at their ready positions; the first waiting group
    (the upper one) decides.

    ## Episode End

    Terminated when no group can take another assignment (every fruit picked or invalid).
    Truncated when the step count (passes included) reaches ``k_max`` (paper: 2000).
    At the end ``info["metrics"]`` holds ``SimResult.to_dict()``.

    ## Arguments

    * ``robot``: robot description (default: the paper's 4-arm robot).
    * ``scene``: a fixed :class:`Scene` for every episode, or ``None`` to generate.
    * ``num_fruits``: count of generated scenes, int or inclusive range ``(lo, hi)``.
    * ``generator``: ``"uniform"`` or ``"clustered"``.
    * ``dynamic``: fruits need two attempts with probability ``p_two_attempts`` (0.2).
    * ``n_max``: fruit capacity of the observation and action (default 50).
    * ``extra_features``: add the optional features (off = the paper's state).
    * ``action_form``: ``"flat"`` or ``"multi"``.
    * ``reward``: a :class:`RewardConfig`.
    * ``k_max``: step limit (2000).
    * ``record_trace``: keep the simulator's trace (full metrics at the end; slower).

    ``reset(options={"scene": scene})`` runs one episode on a given scene.

    ## Version History

    * v0: first version.
    """

    metadata = {"render_modes": []}

    def __init__(self, *, robot: Robot | None = None, scene: Scene | None = None,
                 num_fruits: int | tuple[int, int] = 25, generator: str = "uniform", dynamic: bool = False,
                 p_two_attempts: float = 0.2, n_max: int = 50, extra_features: bool = False,
                 action_form: str = "flat", reward: RewardConfig | None = None, k_max: int = K_MAX,
                 record_trace: bool = False, render_mode: str | None = None) -> None:
        self.robot = paper_robot() if robot is None else robot
        self.source = SceneSource(scene, num_fruits, generator, dynamic, p_two_attempts)
        self.source.check_capacity(int(n_max))
        self.reward_config = RewardConfig() if reward is None else reward
        self.k_max = int(k_max)
        self.record_trace = record_trace
        self.render_mode = render_mode
        self._obs = ObservationBuilder(self.robot, int(n_max), extra_features)
        self._act = ActionCodec(self.robot, int(n_max), action_form)
        self.observation_space = self._obs.observation_space
        self.action_space = self._act.space
        G = self.robot.num_groups
        self._prev_fruit = np.full(G, -1, dtype=np.int64)
        self._prev_arm = np.full(G, -1, dtype=np.int64)
        self._op_time = np.zeros(G)
        self._group_sizes = np.diff(self.robot.group_arm_offsets)
        self._sim: Simulator | None = None
        self._scene: Scene | None = None

    # ----- accessors ------------------------------------------------------------------
    @property
    def obs_layout(self) -> ObsLayout:
        """Where each feature lies in the flat observation."""
        return self._obs.layout

    @property
    def action_codec(self) -> ActionCodec:
        """Encoding and decoding of actions."""
        return self._act

    @property
    def n_max(self) -> int:
        """Fruit capacity."""
        return self._obs.layout.n_max

    @property
    def scene(self) -> Scene:
        """The current episode's (true) scene."""
        if self._scene is None:
            raise HarvestPlanError("the environment has no episode yet; call reset() first")
        return self._scene

    @property
    def simulator(self) -> Simulator:
        """The current episode's simulator (planners may copy or snapshot it; do not step it)."""
        if self._sim is None:
            raise HarvestPlanError("the environment has no episode yet; call reset() first")
        return self._sim

    def action_masks(self) -> np.ndarray:
        """Valid actions now (sb3-contrib's MaskablePPO calls this).

        Returns:
            ``"flat"``: bool ``[n_max * M]``, True where the (fruit, arm) decision is
            available. ``"multi"``: bool ``[n_max + M]``, per-component masks. All False
            once the episode is over.
        """
        return self._act.policy_mask()

    def joint_action_masks(self) -> np.ndarray:
        """The joint (fruit, arm) mask in flat order, bool ``[n_max * M]``, whatever the action form."""
        return self._act.joint_mask

    # ----- episode --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._start(None if options is None else options.get("scene"))
        mask = self._act.update(self._live)
        return self._observe(), {"action_mask": mask.astype(np.int8)}

    @property
    def _live(self) -> Simulator:
        """The episode's simulator; an error before the first ``reset()``."""
        if self._sim is None:
            raise InvalidDecisionError("the episode never started; call reset() first")
        return self._sim

    def _start(self, given: Scene | None) -> None:
        """A new episode: the given, fixed or a freshly drawn scene, and its simulator."""
        if given is not None:
            scene = given
        elif self.source.is_fixed and self._scene is not None:
            scene = self._scene
        elif self.source.scene is not None:
            scene = self.source.draw(self.robot, self.np_random)
        else:
            scene = draw_reachable(self.robot, lambda: self.source.draw(self.robot, self.np_random))
        self._obs.check_fits(scene)
        if self._sim is not None and scene is self._scene:
            self._sim.reset()
        else:
            self._sim = Simulator(self.robot, scene, k_max=self.k_max, record_trace=self.record_trace)
        self._scene = scene
        if self._sim.done:
            raise HarvestPlanError("no arm can reach any fruit of the scene; the episode would be empty. "
                                   "Check the scene against the robot's reach, or use another robot description")
        self._obs.begin(scene, self._sim)
        self._prev_fruit[:] = -1
        self._prev_arm[:] = -1
        self._op_time[:] = 0.0

    def _observe(self) -> np.ndarray:
        return self._obs.build(self._live, self._prev_fruit, self._prev_arm, self._op_time)

    def step(self, action: int | np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        sim = self._sim
        if sim is None or sim.done:
            raise InvalidDecisionError("the episode is over (or never started); call reset() first")
        fruit, arm_local = self._act.decode(action)
        g = sim.deciding_group
        m0 = sim.makespan_s
        out = self._decide(g, fruit, arm_local)
        terminated, truncated = sim.terminated, sim.truncated
        harvested = terminated and self._all_harvested()
        reward, terms = step_reward(self.reward_config, out, m0, sim.makespan_s,
                                    harvested=harvested, truncated=truncated)
        mask = self._act.update(sim)
        info = self._info(g, fruit, arm_local, out, terms, mask)
        if terminated or truncated:
            info["metrics"] = _metrics_dict(sim.result())
        return self._observe(), reward, terminated, truncated, info

    def _decide(self, g: int, fruit: int, arm_local: int) -> StepOutcome | None:
        """Apply a decision through the simulator; ``None`` for a pass on a padding row or missing arm."""
        sim = self._live
        if not (0 <= fruit < sim.num_fruits and 0 <= arm_local < self._group_sizes[g]):
            sim.pass_turn()  # a padding row or a missing arm slot: the paper's pass
            return None
        out = sim.decide(fruit, arm_local)
        if not out.passed:
            self._prev_fruit[g] = fruit
            self._prev_arm[g] = arm_local
            self._op_time[g] = max(self._op_time[g], out.place_end_s)
        return out

    def _all_harvested(self) -> bool:
        """No target left on the tree: every fruit picked or invalid (Table 3's remaining = 0)."""
        return bool(np.all(ks.is_finished(ks.statuses(self._live.state), self.robot.num_arms)))

    def _info(self, g: int, fruit: int, arm_local: int, out: StepOutcome | None, terms: dict[str, float],
              mask: np.ndarray) -> dict[str, Any]:
        sim = self._live
        passed = out is None or out.passed
        info: dict[str, Any] = dict(terms)
        info["r_time"] = terms["r_time_aeg"] + terms["r_time_rp"] + terms["r_time_idle"]
        info.update(group=g, fruit_id=fruit, arm_local=arm_local,
                    arm_id=int(self.robot.group_arm_offsets[g]) + arm_local, passed=passed,
                    makespan_s=sim.makespan_s, step=sim.steps, action_mask=mask.astype(np.int8))
        if out is not None and not passed:
            info.update(start_s=out.start_s, place_end_s=out.place_end_s, wait_s=out.wait_s,
                        wait_cause=out.wait_cause, new_fruit=out.new_fruit)
        return info
