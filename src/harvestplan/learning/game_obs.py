"""Policies that read the game env's own state S_k (the paper's, Sec. 3.2.1): layout and evaluation.

``observation = "game"`` in a training config (the ``paper-method`` preset) trains the Fig. 4
network on :class:`harvestplan.game.MultiArmHarvestEnv`'s faithful observation instead of
:mod:`harvestplan.learning.features`. Such a policy is evaluated by running the env itself:
the env keeps the state the observation needs (each group's previous target, its arm and
its operational time), and the simulator behind it is the one every planner is timed with.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harvestplan.errors import PolicyFileError
from harvestplan.game.env import MultiArmHarvestEnv
from harvestplan.game.observation import ObsLayout as GameLayout
from harvestplan.planners.base import Planner, PlanResult, realised_plan
from harvestplan.robot.description import Robot
from harvestplan.scene.scene import Scene

if TYPE_CHECKING:  # torch loads only when a policy runs (keeps the planner registry fast)
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy


def game_layout_dict(robot: Robot, n_max: int) -> dict[str, Any]:
    """The policy-file ``layout`` of a game-observation policy (``build_policy`` reads the sizes)."""
    lay = GameLayout.for_robot(robot, n_max, False)
    return {"source": "game", "n_max": lay.n_max, "num_groups": lay.num_groups, "num_arms": lay.num_arms,
            "max_arms": lay.max_arms_per_group, "fruit_feat": lay.fruit_feat,
            "global_feat": lay.group_size + lay.num_groups}


def run_episode(policy: MaskableActorCriticPolicy, robot: Robot, scene: Scene, n_max: int, *,
                env: MultiArmHarvestEnv | None = None, deterministic: bool = True,
                rng: np.random.Generator | None = None) -> dict[str, Any]:
    """One episode of ``scene`` in the game env, the policy deciding; returns ``info["metrics"]``.

    Args:
        policy: An SB3 maskable policy over the game observation.
        robot: Robot description.
        scene: The (true) scene; the env shows the policy its observed positions.
        n_max: The policy's fruit capacity.
        env: An env to reuse (made when ``None``).
        deterministic: Argmax decoding when True, sampling from the policy otherwise.
        rng: Seeds torch's sampler when ``deterministic`` is False.
    """
    import torch as th

    env = env or MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max))
    if rng is not None:
        th.manual_seed(int(rng.integers(2**31)))
    obs, _ = env.reset(options={"scene": scene})
    policy.set_training_mode(False)
    while True:
        with th.inference_mode():
            act, _ = policy.predict(obs, deterministic=deterministic, action_masks=env.action_masks())
        obs, _, term, trunc, info = env.step(int(act))
        if term or trunc:
            return info["metrics"]


def evaluate_game(policy: MaskableActorCriticPolicy, robot: Robot, scenes: dict[str, list[Scene]], n_max: int) -> dict[str, float]:
    """Mean makespan and remaining fruits per scene set (greedy decoding), keys ``eval_<set>_...``."""
    env = MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max))
    out: dict[str, float] = {}
    for tag, group in scenes.items():
        res = [run_episode(policy, robot, sc, n_max, env=env) for sc in group]
        out[f"eval_{tag}_makespan_s"] = float(np.mean([r["makespan_s"] for r in res]))
        out[f"eval_{tag}_remaining"] = float(np.mean([r["remaining"] for r in res]))
    return out


PAPER_METHOD_POLICY = "paper_method"  # learning/policies/paper_method.{safetensors,json}


def paper_method_policy_path() -> Path:
    """Stem of the shipped paper's-method policy (the newest checkpoint of /work/runs/paper-method)."""
    return Path(str(resources.files("harvestplan.learning").joinpath("policies", PAPER_METHOD_POLICY)))


class PaperMethodPlanner(Planner):
    """The paper's method as written: the Fig. 4 network on the game env's S_k (``ppo-paper``).

    ``solve`` runs :class:`MultiArmHarvestEnv` on the true scene (the env shows observed
    positions and keeps the previous-target and operational-time state of S_k); the
    policy decides whenever a group waits; only its decisions are timed as calculation.

    Args:
        policy: Policy file stem (default: the shipped paper's-method policy).
        sample: Sample actions from the policy (seeded by ``solve``'s seed) instead of argmax.
    """

    name = "ppo-paper"

    def provenance(self) -> dict[str, Any]:
        """The policy file's identity (:func:`~harvestplan.learning.policy_files.policy_provenance`)."""
        from harvestplan.learning.policy_files import policy_provenance

        return policy_provenance(None if self._loaded is None else self._loaded[1])

    def __init__(self, policy: str | Path | None = None, sample: bool = False) -> None:
        from harvestplan.learning.policy_files import load_policy

        self.policy_path, self.sample = policy, bool(sample)
        self._loaded: tuple[MaskableActorCriticPolicy, dict[str, Any]] | None = None
        self._error: PolicyFileError | None = None
        try:
            self._loaded = load_policy(paper_method_policy_path() if policy is None else policy)
        except PolicyFileError as exc:
            self._error = exc

    def solve(self, robot: Robot, scene: Scene, *, seed: int = 0, stop: Any = None) -> PlanResult:
        """One rollout of the policy (``stop`` is accepted for the common interface and ignored)."""
        import torch as th

        from harvestplan.learning.policy_io import check_compatible

        if self._error is not None:
            raise self._error
        assert self._loaded is not None, "the policy loads when the planner is made"
        module, meta = self._loaded
        if meta.get("observation") != "game":
            raise PolicyFileError(f"policy {self.policy_path} reads observation {meta.get('observation')!r}, "
                                  "not the game env's S_k; use the ppo planner for it")
        check_compatible(meta, robot=robot, n_max=None, where=str(self.policy_path or paper_method_policy_path()))
        th.set_num_threads(1)
        n_max = int(meta["n_max"])
        if scene.num_fruits > n_max:
            raise PolicyFileError(f"the paper's network was trained for at most n_max={n_max} fruits; "
                                  f"this scene has {scene.num_fruits}")
        env = MultiArmHarvestEnv(robot=robot, n_max=n_max, num_fruits=(1, n_max), record_trace=True)
        th.manual_seed(seed)
        obs, _ = env.reset(options={"scene": scene})
        calc, done = 0.0, False
        while not done:
            t0 = time.perf_counter()
            with th.inference_mode():
                act, _ = module.predict(obs, deterministic=not self.sample, action_masks=env.action_masks())
            calc += time.perf_counter() - t0
            obs, _, term, trunc, _ = env.step(int(act))
            done = term or trunc
        result = env.simulator.result().with_planning_time(calc)
        return PlanResult(self.name, result, realised_plan(result, robot))


def register(register_planner: Callable[..., None]) -> None:
    """Add ``ppo-paper`` and ``ppo-paper-sampled`` through ``register_planner`` (entry point ``paper-method``)."""
    register_planner("ppo-paper", PaperMethodPlanner,
                     "the paper's method as written: Fig. 4 network on the game's S_k, pure PPO, curriculum; argmax",
                     extra="rl")
    register_planner("ppo-paper-sampled", lambda policy=None: PaperMethodPlanner(policy=policy, sample=True),
                     "ppo-paper sampling its actions (seeded), as a stochastic policy runs", extra="rl")
