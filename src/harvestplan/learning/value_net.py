"""A learned value of the student policy, V^pi(s): the makespan still to come from a state (issue 11).

The value network is the per-fruit network of :mod:`harvestplan.learning.extractors`
(:class:`FruitAttentionNet`, started from the student's weights) with a value output: the pooled
embedding (masked mean and max of the fruit tokens, plus the global vector) through the
network's ``value_latent`` and one linear layer with two outputs ``(a, b)``::

    V(s) = a * k / 2 + b        (10 s units; k = active fruit tokens, so V grows with the work left)

It reads **every** active fruit (no token window: the time still to come depends on all of
them). The target is the exact remaining makespan under the student's own plan,
``(makespan - now) / 10 s``, from the one simulator (:mod:`harvestplan.learning.value_fit`).

Value files are policy files (:mod:`harvestplan.learning.policy_io`: safetensors + JSON with
checksums, never pickle) whose metadata carries ``head = "value"`` and the student it values
(``student_sha256``); :func:`load_value` refuses a policy file, a foreign robot (through
:func:`check_robot`, as the student) or a corrupt file with a one-line reason.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from torch import nn

from harvestplan.errors import PolicyFileError
from harvestplan.learning.features import TIME_SCALE_S

if TYPE_CHECKING:
    from harvestplan.learning.extractors import FruitAttentionNet
    from harvestplan.robot.description import Robot

VALUE_HEAD = "value"
MAKE_VALUE = "python benchmarks/bench_value_lookahead.py train OUT"


class ValueNet(nn.Module):
    """The per-fruit network with a value output (module docstring).

    Args:
        fruit_net: The student's per-fruit network; a deep copy is trained (the student is untouched).
    """

    def __init__(self, fruit_net: FruitAttentionNet) -> None:
        super().__init__()
        self.net = copy.deepcopy(fruit_net)
        self.head = nn.Linear(self.net.d, 2)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)
        with th.no_grad():
            self.head.bias[0] = 1.6  # about 8 s per fruit left with two groups at work: a start, not a fit

    def forward(self, tokens: th.Tensor, glob: th.Tensor) -> th.Tensor:
        """Remaining makespan ``[B]`` (10 s units) of states ``tokens [B, n, F]``, ``glob [B, U]``."""
        x, pad, g = self.net.encode(tokens, glob)
        keep = (~pad).unsqueeze(-1).to(x.dtype)
        k = keep.sum(1)
        mean = (x * keep).sum(1) / k.clamp(min=1.0)
        mx = x.masked_fill(pad.unsqueeze(-1), -1e4).max(1).values
        h = self.head(self.net.value_latent(th.cat([mean, mx, g], dim=-1)))
        return h[:, 0] * k[:, 0] / 2.0 + h[:, 1]


def pad_tokens(parts: list[np.ndarray], fruit_feat: int) -> np.ndarray:
    """Stack states' active tokens ``[k_i, F]`` into ``[B, max k_i, F]`` (padding rows all zero: masked)."""
    width = max([len(p) for p in parts] + [1])
    out = np.zeros((len(parts), width, fruit_feat), dtype=np.float32)
    for i, p in enumerate(parts):
        out[i, : len(p)] = p
    return out


def value_meta(student_meta: dict[str, Any], training: dict[str, Any]) -> dict[str, Any]:
    """Metadata of a value file for the student of ``student_meta`` (its layout, sizes and robot)."""
    keep = ("network", "layout", "net", "n_max", "robot_name", "robot_hash")
    return {**{k: student_meta[k] for k in keep if k in student_meta}, "head": VALUE_HEAD,
            "student_sha256": str(student_meta.get("weights_sha256", "")), "time_scale_s": TIME_SCALE_S,
            "training": training}


def save_value(path: str | Path, model: ValueNet, meta: dict[str, Any]) -> Path:
    """Write a value file (``<stem>.safetensors`` + ``<stem>.json``); returns the stem."""
    from harvestplan.learning.policy_io import save_policy

    return save_policy(path, model, meta)


def load_value(path: str | Path | None, robot: Robot) -> tuple[ValueNet, dict[str, Any]]:
    """The value network of a value file, in eval mode, checked for ``robot``.

    Raises:
        PolicyFileError: None given, missing, corrupt, not a value file, or a robot it cannot plan for.
    """
    from harvestplan.learning.policy_files import build_policy, check_robot
    from harvestplan.learning.policy_io import load_policy_file, load_state_into

    if path is None:
        raise PolicyFileError(f"the lookahead option needs a value file: pass value=PATH (`{MAKE_VALUE}` makes one)")
    where = str(path)
    try:
        pf = load_policy_file(path)
    except PolicyFileError as exc:
        raise PolicyFileError(f"value file: {exc} (`{MAKE_VALUE}` makes one)") from None
    if pf.meta.get("head") != VALUE_HEAD:
        raise PolicyFileError(f"{where} is a policy file, not a value file (no head = 'value'); pass a value file "
                              f"made by `{MAKE_VALUE}`")
    check_robot(pf.meta, robot, where)
    try:
        student = build_policy(pf.meta)
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyFileError(f"value file {where}: metadata is incomplete or inconsistent: {exc}") from None
    from harvestplan.learning.extractors import FruitAttentionPolicy

    if not isinstance(student, FruitAttentionPolicy):
        raise PolicyFileError(f"value file {where}: network {pf.meta.get('network')!r} has no per-fruit network")
    model = ValueNet(student.fruit_net)
    load_state_into(model, pf)
    model.eval()
    return model, pf.meta
