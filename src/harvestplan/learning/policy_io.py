"""Policy files that are safe to share: tensors in safetensors, settings in JSON, never pickle.

A checkpoint is two files with one stem::

    <stem>.safetensors   policy weights ("policy/<name>") and, for training checkpoints,
                         the optimizer's tensors ("optim/<param index>/<key>")
    <stem>.json          format, network and its sizes, observation layout, n_max, robot name
                         and hash, training config, step count, stage, optimizer settings,
                         evaluation scores, and the SHA-256 of the .safetensors file

Loading parses JSON and safetensors only, so opening a policy file can never run code from
it (SB3's own ``save()`` pickles; we do not use it). A file that fails its checksum, cannot
be parsed, or does not fit the robot or the fruit capacity raises
:class:`harvestplan.errors.PolicyFileError` with what is wrong and what to do. Both files
are written atomically (weights first, then the JSON that vouches for them).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch as th
from safetensors import SafetensorError
from safetensors.torch import load as st_load
from safetensors.torch import save as st_save

from harvestplan.errors import PolicyFileError
from harvestplan.robot.description import Robot
from harvestplan.util.files import atomic_write_bytes, atomic_write_text

FORMAT = "harvestplan-policy"
FORMAT_VERSION = 2  # 2: the JSON is covered by ``meta_sha256`` too (1 had only the weights' checksum)
MAX_WEIGHTS_BYTES = 256 * 1024 * 1024
MAX_META_BYTES = 4 * 1024 * 1024
# sizes a policy file may ask for, checked before any network is built (so before any allocation)
SIZE_LIMITS = {"n_max": 4096, "fruit_feat": 256, "pair_offset": 1 << 20, "pair_feat": 256, "max_arms": 256,
               "global_feat": 1 << 16, "d_model": 512, "num_layers": 8, "num_heads": 32, "num_tokens": 256,
               "token_dim": 512, "features_dim": 4096}


def meta_digest(meta: dict[str, Any]) -> str:
    """SHA-256 of a policy file's JSON settings (canonical form, without the ``meta_sha256`` field itself)."""
    body = {k: v for k, v in meta.items() if k != "meta_sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def check_sizes(meta: dict[str, Any], where: str) -> None:
    """Refuse a file whose network sizes or observation layout are missing or out of bounds (before building)."""
    lay, net = meta.get("layout"), meta.get("net", {})
    if not isinstance(lay, dict) or not isinstance(net, dict):
        raise PolicyFileError(f"policy {where}: 'layout' and 'net' must be objects; the file is corrupt")
    for src, table in (("layout", lay), ("net", net)):
        for k, v in table.items():
            lim = SIZE_LIMITS.get(k)
            if lim is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= lim:
                raise PolicyFileError(f"policy {where}: {src}.{k} = {v!r} is out of bounds (an integer in [0, {lim}])")

def robot_hash(robot: Robot) -> str:
    """SHA-256 (first 16 hex digits) of everything in a robot description that affects planning."""
    from harvestplan.robot.io import robot_to_dict

    d = robot_to_dict(robot)
    d.pop("name", None)
    d.pop("energy", None)
    d.pop("platform", None)  # the vehicle along a row does not change a stationary plan
    for g in d["groups"]:  # ready positions are the start state (observed), not the design
        g.pop("home_z_m", None)
        for a in g["arms"]:
            a.pop("home_x_m", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def stem_of(path: str | Path) -> Path:
    """The common stem of a checkpoint's two files (accepts either file or the bare stem)."""
    p = Path(path)
    return p.with_suffix("") if p.suffix in (".json", ".safetensors") else p


@dataclass(frozen=True)
class PolicyFile:
    """A loaded checkpoint: metadata and tensors (CPU)."""

    meta: dict[str, Any]
    policy_state: dict[str, th.Tensor]
    optim_tensors: dict[str, th.Tensor]

    @property
    def step(self) -> int:
        """Environment steps the policy was trained for."""
        return int(self.meta.get("step", 0))


def _optimizer_split(opt: th.optim.Optimizer) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
    sd = opt.state_dict()
    tensors: dict[str, th.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for idx, st in sd["state"].items():
        for k, v in st.items():
            if isinstance(v, th.Tensor):
                tensors[f"optim/{idx}/{k}"] = v.detach().cpu().clone().contiguous()
            else:
                scalars.setdefault(str(idx), {})[k] = v
    return tensors, {"param_groups": sd["param_groups"], "scalars": scalars}


def save_policy(path: str | Path, policy: th.nn.Module, meta: dict[str, Any],
                optimizer: th.optim.Optimizer | None = None) -> Path:
    """Write ``<stem>.safetensors`` and ``<stem>.json``; returns the stem.

    Args:
        path: Stem, or either file name.
        policy: The module whose ``state_dict`` is saved.
        meta: JSON-ready metadata (network, layout, robot, config, step, ...).
        optimizer: Saved too when given (training checkpoints, for resuming).
    """
    stem = stem_of(path)
    # clone: SB3 registers the shared extractor under several names, and safetensors refuses aliases
    tensors = {f"policy/{k}": v.detach().cpu().clone().contiguous() for k, v in policy.state_dict().items()}
    meta = dict(meta)
    if optimizer is not None:
        opt_t, opt_meta = _optimizer_split(optimizer)
        tensors.update(opt_t)
        meta["optimizer"] = opt_meta
    blob = st_save(tensors, metadata={"format": FORMAT})
    meta.update(format=FORMAT, format_version=FORMAT_VERSION, weights_sha256=hashlib.sha256(blob).hexdigest())
    meta["meta_sha256"] = meta_digest(meta)
    atomic_write_bytes(stem.with_suffix(".safetensors"), blob)
    atomic_write_text(stem.with_suffix(".json"), json.dumps(meta, indent=1, sort_keys=True))
    return stem


def load_policy_file(path: str | Path, *, robot: Robot | None = None, n_max: int | None = None) -> PolicyFile:
    """Read a checkpoint without running any code from it, and check that it fits.

    Args:
        path: Stem, or either file name.
        robot: When given, the file must have been trained for this robot (same hash).
        n_max: When given, the file's fruit capacity must equal it.

    Raises:
        PolicyFileError: Missing, corrupt, foreign, or mismatched file.
    """
    stem = stem_of(path)
    jp, wp = stem.with_suffix(".json"), stem.with_suffix(".safetensors")
    if not jp.is_file() or not wp.is_file():
        raise PolicyFileError(f"policy {stem}: need both {jp.name} and {wp.name}; train one with "
                              "`harvestplan train` or point to an existing checkpoint")
    from harvestplan.util.validate import loads_json_bounded, read_text_bounded

    meta = loads_json_bounded(read_text_bounded(jp, "policy file", PolicyFileError, MAX_META_BYTES), f"policy {jp}",
                              PolicyFileError, allow_nonfinite=True)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise PolicyFileError(f"{jp} is not a harvestplan policy file (format field missing or wrong)")
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise PolicyFileError(f"{jp} has format version {version!r}; this harvestplan reads version {FORMAT_VERSION} "
                              "(version 1 files do not cover their settings by a checksum: retrain or re-save them)")
    if meta.get("meta_sha256") != meta_digest(meta):
        raise PolicyFileError(f"{jp} does not match its own checksum (meta_sha256): its settings were edited or are "
                              "corrupt; restore the file or retrain")
    check_sizes(meta, str(stem))
    if wp.stat().st_size > MAX_WEIGHTS_BYTES:
        raise PolicyFileError(f"{wp} is larger than {MAX_WEIGHTS_BYTES} bytes; not a harvestplan policy")
    blob = wp.read_bytes()
    if hashlib.sha256(blob).hexdigest() != meta.get("weights_sha256"):
        raise PolicyFileError(f"{wp} does not match the checksum in {jp.name}: the weights are corrupt or "
                              "belong to another checkpoint")
    try:
        tensors = st_load(blob)
    except (SafetensorError, ValueError, RuntimeError) as exc:
        raise PolicyFileError(f"{wp} cannot be read as safetensors ({exc}); the file is corrupt") from None
    check_compatible(meta, robot=robot, n_max=n_max, where=str(stem))
    pol = {k[len("policy/"):]: v for k, v in tensors.items() if k.startswith("policy/")}
    opt = {k: v for k, v in tensors.items() if k.startswith("optim/")}
    if not pol:
        raise PolicyFileError(f"{wp} holds no policy tensors")
    return PolicyFile(meta, pol, opt)


def check_compatible(meta: dict[str, Any], *, robot: Robot | None, n_max: int | None, where: str) -> None:
    """Raise :class:`PolicyFileError` when a checkpoint's robot or capacity differs from the given ones."""
    if robot is not None and meta.get("robot_hash") != robot_hash(robot):
        raise PolicyFileError(f"policy {where} was trained for robot {meta.get('robot_name')!r} "
                              f"(hash {meta.get('robot_hash')}), not for {robot.name!r} (hash {robot_hash(robot)}); "
                              "train a policy for this robot description")
    if n_max is not None and int(meta.get("n_max", -1)) != int(n_max):
        raise PolicyFileError(f"policy {where} has fruit capacity n_max={meta.get('n_max')}, but {n_max} was asked "
                              "for; use the same n_max or retrain")


def load_optimizer_state(optimizer: th.optim.Optimizer, pf: PolicyFile) -> None:
    """Restore an optimizer saved by :func:`save_policy` (raises PolicyFileError when it does not fit)."""
    om = pf.meta.get("optimizer")
    if om is None:
        raise PolicyFileError("checkpoint holds no optimizer state (a shipped policy?); cannot resume from it")
    state: dict[int, dict[str, Any]] = {}
    for key, v in pf.optim_tensors.items():
        _, idx, k = key.split("/", 2)
        state.setdefault(int(idx), {})[k] = v
    for idx, sc in om.get("scalars", {}).items():
        state.setdefault(int(idx), {}).update(sc)
    try:
        optimizer.load_state_dict({"state": state, "param_groups": om["param_groups"]})
    except (ValueError, KeyError, RuntimeError) as exc:
        raise PolicyFileError(f"optimizer state does not fit this network: {exc}") from None


def load_state_into(module: th.nn.Module, pf: PolicyFile) -> None:
    """``module.load_state_dict`` with a PolicyFileError when the shapes or names differ."""
    try:
        module.load_state_dict(pf.policy_state, strict=True)
    except RuntimeError as exc:
        first = str(exc).splitlines()[0]
        raise PolicyFileError(f"policy weights do not fit network {pf.meta.get('network')!r}: {first}") from None
