"""Policy files by name and path: the shipped and packaged policies, loading (cached), checks.

:func:`load_policy` returns the SB3 policy and metadata of a file (the shipped one by default);
:func:`check_robot` says whether a file can plan for a robot and, when not, which planner to
use instead; :func:`build_policy` makes the untrained network a file's metadata describes.
"""

from __future__ import annotations

import logging
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harvestplan.errors import ConfigError, PolicyFileError
from harvestplan.learning.features import FeatureLayout, transfer_problem
from harvestplan.robot.description import Robot

if TYPE_CHECKING:  # torch loads only when a policy is loaded (keeps the registry fast)
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

    from harvestplan.learning.policy_io import PolicyFile

log = logging.getLogger(__name__)

SHIPPED_POLICY = "fruit_attention_cpu"


PACKAGED_POLICIES = {"lns": "fruit_attention_lns"}
"""Other policies inside the package, by the name a config's ``init_policy`` may use: ``lns`` is the
policy shipped until session 4 (LNS cloning + 180 k PPO steps), the start of ``--preset cpu-pilot``."""


def shipped_policy_path() -> Path:
    """Stem of the policy shipped inside the package (``learning/policies/``)."""
    return Path(str(resources.files("harvestplan.learning").joinpath("policies", SHIPPED_POLICY)))


def packaged_policy_path(name: str) -> Path | None:
    """Stem of a named policy of :data:`PACKAGED_POLICIES` (None for any other name)."""
    stem = PACKAGED_POLICIES.get(name)
    return None if stem is None else Path(str(resources.files("harvestplan.learning").joinpath("policies", stem)))


def policy_provenance(meta: dict[str, Any] | None) -> dict[str, Any]:
    """A loaded policy's identity for the experiments' job cache: its weights' checksum and step.

    Args:
        meta: The metadata the planner loaded with its policy (None: the file could not be loaded).
    """
    if meta is None:
        return {"policy_weights_sha256": None}  # not loadable: the planner itself says why when it runs
    return {"policy_weights_sha256": str(meta.get("weights_sha256", ""))[:16], "policy_step": int(meta.get("step", 0))}


def module_from_file(pf: PolicyFile, where: str) -> MaskableActorCriticPolicy:
    """The network of a loaded policy file, weights in, in inference mode."""
    from harvestplan.learning.policy_io import load_state_into

    try:
        module = build_policy(pf.meta)
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyFileError(f"{where}: metadata is incomplete or inconsistent: {exc}") from None
    load_state_into(module, pf)
    module.set_training_mode(False)
    return module


def build_policy(meta: dict[str, Any]) -> MaskableActorCriticPolicy:
    """An untrained SB3 policy of the network, layout and sizes recorded in ``meta``."""
    from gymnasium import spaces

    from harvestplan.learning.extractors import policy_spec

    lay = meta["layout"]
    obs_dim = int(lay["n_max"]) * int(lay["fruit_feat"]) + int(lay["global_feat"])
    cls, kw = policy_spec(meta["network"], lay, meta.get("net", {}))
    return cls(spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32), spaces.Discrete(int(lay["n_max"]) * int(lay["max_arms"])),
               lambda _: 0.0, **kw)


def token_limit(meta: dict[str, Any], max_tokens: int | None) -> int | None:
    """The planners' ``max_tokens`` option resolved: None -> the policy's ``n_max``, 0 -> no limit."""
    if max_tokens is None:
        return int(meta["layout"]["n_max"])
    if int(max_tokens) < 0:
        raise ConfigError(f"ppo option max_tokens must be >= 0 (0: every fruit), got {max_tokens}")
    return int(max_tokens) or None


def check_robot(meta: dict[str, Any], robot: Robot, where: str) -> None:
    """Raise :class:`PolicyFileError` when a policy cannot plan for ``robot``, naming what to use instead.

    A per-fruit policy runs on its own robot, and without retraining on any robot whose beams
    carry at most its arm slots (any number of beams: each decision sees the deciding beam and
    its neighbour, :meth:`ObservationEncoder.view_for`). The paper's flat network is tied to
    its robot.
    """
    from harvestplan.learning.policy_io import robot_hash

    if meta.get("robot_hash") == robot_hash(robot):
        return
    lay = meta["layout"]
    why = ("the paper's flat network (Fig. 4) is tied to the robot it was trained for"
           if meta.get("network") != "fruit_attention"
           else transfer_problem(FeatureLayout(int(lay["n_max"]), int(lay["num_groups"]), int(lay["num_arms"]),
                                           int(lay["max_arms"])), robot))
    if why is not None:
        raise PolicyFileError(f"policy {where} cannot plan for robot {robot.name!r}: {why}; use planner 'greedy' "
                              "(fast) or 'best' (search) for this robot, or train a policy for it")
    log.info("policy %s (trained for %s) runs on robot %s through beam views", where, meta.get("robot_name"),
             robot.name)


_LOADED: dict[str, tuple[MaskableActorCriticPolicy, dict[str, Any]]] = {}


def load_policy(policy: str | Path | None) -> tuple[MaskableActorCriticPolicy, dict[str, Any]]:
    """The SB3 policy and metadata of a policy file (default: the shipped one), cached per path."""
    from harvestplan.learning.policy_io import load_policy_file, stem_of

    path = shipped_policy_path() if policy is None else Path(policy)
    js = stem_of(path).with_suffix(".json")
    key = f"{js.resolve()}:{js.stat().st_mtime_ns if js.exists() else 0}"  # a rewritten file is reloaded
    if key not in _LOADED:
        pf = load_policy_file(path)
        module = module_from_file(pf, f"policy {path}")
        _LOADED.clear()
        _LOADED[key] = (module, pf.meta)
    return _LOADED[key]
