"""The refit of rollout expert iteration: targets from the rollouts' makespans (issue 11, session 7).

Every labelled state stores its candidate decisions (``cands [N, K]``, indices into the
student's view, -1 padding) and their rollout makespans (``vals [N, K]``, NaN padding). The
refit (:func:`fit`) trains the policy's masked logits towards one of two targets
(``ExpertConfig.target``):

- ``label``: cross-entropy on the label (the best candidate, the student's own choice kept
  unless beaten by ``tie_s``): the method of sessions 5-6;
- ``soft``: cross-entropy on a distribution over the candidates,
  ``q_j ~ exp(-(v_j - min v) / soft_temp_s)``: near-ties share the mass, so they stop counting
  as errors, and the makespan margin of a clear winner is kept.

Each state is weighted by ``min(1, (max v - min v) / weight_scale_s)`` when ``weight_scale_s > 0``
(a state whose candidates all end the same carries no signal). With ``holdout_share > 0`` a
seeded share of the states is held out: each epoch reports its accuracy (argmax = the best
candidate) and regret (mean makespan of the argmax's candidate over the best, where the argmax is
a candidate), and the weights of the epoch with the lowest held-out loss are kept.
Chunks saved before session 7 have no candidates: their label is the only candidate.
"""

from __future__ import annotations

import copy
import logging
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th

from harvestplan.learning.expert_config import ExpertConfig

if TYPE_CHECKING:
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy

log = logging.getLogger(__name__)


def candidate_targets(data: dict[str, np.ndarray], ecfg: ExpertConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(cands [N, K] int64, q [N, K] float32 target, w [N] float32 state weight)`` of the config's target."""
    cands, vals, labels = data["cands"], data["vals"].astype(np.float64), data["labels"]
    valid = cands >= 0
    v = np.where(valid, vals, np.inf)
    vmin = v.min(axis=1, keepdims=True)
    spread = np.where(valid, vals, -np.inf).max(axis=1) - vmin[:, 0]
    if ecfg.target == "soft":
        z = np.where(valid, -(v - vmin) / ecfg.soft_temp_s, -np.inf)
        q = np.exp(z - z.max(axis=1, keepdims=True))
        q /= q.sum(axis=1, keepdims=True)
    else:
        q = (cands == labels[:, None]).astype(np.float64)  # the label is always one of its candidates
    w = np.ones(len(labels)) if ecfg.weight_scale_s <= 0 else np.minimum(1.0, spread / ecfg.weight_scale_s)
    return cands, q.astype(np.float32), w.astype(np.float32)


def _loss(logp: th.Tensor, cands: th.Tensor, q: th.Tensor, w: th.Tensor) -> th.Tensor:
    """Weighted cross-entropy of the candidate target: ``sum_i w_i * -sum_j q_ij log p(c_ij) / sum_i w_i``."""
    lp = logp.gather(1, cands.clamp(min=0))
    per = -(q * lp).sum(dim=1)
    return (w * per).sum() / w.sum().clamp(min=1e-6)


def _metrics(policy: MaskableActorCriticPolicy, d: dict[str, th.Tensor]) -> dict[str, float]:
    """Loss, accuracy (argmax = the best candidate; ``label_accuracy``: = the label) and regret (s) on these states."""
    from harvestplan.learning.bc import _forward

    cands, vals = d["cands"], d["vals"]
    with th.no_grad():
        _, logits = _forward(policy, d["obs"], d["masks"])
        logp = th.log_softmax(logits, dim=1)
        loss = float(_loss(logp, cands, d["q"], d["w"]))
        arg = logits.argmax(dim=1, keepdim=True)
        hit = (cands == arg) & (cands >= 0)
        v = th.where(cands >= 0, vals, th.full_like(vals, float("inf")))
        best = v.argmin(dim=1)
        acc = float((cands.gather(1, best[:, None])[:, 0] == arg[:, 0]).float().mean())
        inside = hit.any(dim=1)
        reg = (th.where(hit, vals, th.zeros_like(vals)).sum(1) - v.min(1).values)[inside]
    return {"loss": loss, "accuracy": acc, "label_accuracy": float((d["labels"] == arg[:, 0]).float().mean()),
            "regret_s": float(reg.mean()) if len(reg) else 0.0,
            "regret_se_s": float(reg.std() / np.sqrt(len(reg))) if len(reg) > 1 else 0.0,
            "in_candidates": float(inside.float().mean())}


def evaluate(policy: MaskableActorCriticPolicy, data: dict[str, np.ndarray], ecfg: ExpertConfig) -> dict[str, float]:
    """Loss, accuracy, label accuracy and regret (s, with its standard error) of the policy on labelled states."""
    return _metrics(policy, _tensors(data, ecfg))


def _split(n: int, share: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Train and held-out state indices (a seeded permutation; no held-out states when ``share`` is 0)."""
    perm = np.random.default_rng([seed, 7]).permutation(n)
    k = int(round(n * share)) if n > 1 else 0
    return np.sort(perm[k:]), np.sort(perm[:k])


def _tensors(data: dict[str, np.ndarray], ecfg: ExpertConfig) -> dict[str, th.Tensor]:
    """The states' tensors of the refit: inputs, candidate targets, weights, labels and makespans."""
    cands_np, q_np, w_np = candidate_targets(data, ecfg)
    vals = np.nan_to_num(data["vals"]).astype(np.float32)
    return {k: th.as_tensor(a) for k, a in (("obs", data["obs"]), ("masks", data["masks"]), ("cands", cands_np),
                                            ("q", q_np), ("w", w_np), ("labels", data["labels"]), ("vals", vals))}


def fit(policy: MaskableActorCriticPolicy, data: dict[str, np.ndarray], ecfg: ExpertConfig, *, seed: int,
        reference: MaskableActorCriticPolicy | None = None,
        holdout: dict[str, np.ndarray] | None = None) -> dict[str, float]:
    """Refit the policy's masked logits on the candidate targets (its own Adam); the metrics of the kept epoch.

    With ``reference`` and ``ecfg.kl_coef > 0`` the loss adds ``kl_coef * KL(reference || policy)``
    on the same states: an anchor to the starting policy where the labels are few or noisy.
    ``holdout``: states held out as given (arrays as ``data``'s), scored and early-stopped on as
    ``holdout_share``'s would be; every state of ``data`` is then trained on.
    """
    from harvestplan.learning.bc import _forward

    t = _tensors(data, ecfg)
    if holdout is None:
        tr, ho = _split(len(data["labels"]), ecfg.holdout_share, seed)
        held = {k: v[th.as_tensor(ho)] for k, v in t.items()}
        train = {k: v[th.as_tensor(tr)] for k, v in t.items()}
    else:
        train, held = t, _tensors(holdout, ecfg)
    ho_count = len(held["labels"])
    ref_logp = _reference_logp(reference, train, ecfg)
    gen = th.Generator().manual_seed(seed)
    opt = th.optim.Adam(policy.parameters(), lr=ecfg.learning_rate)
    n, stats = len(train["labels"]), {}
    kept: tuple[float, tuple[dict[str, Any], dict[str, float]] | None] = (float("inf"), None)
    for epoch in range(ecfg.epochs):
        policy.set_training_mode(True)
        for idx in th.randperm(n, generator=gen).split(ecfg.batch_size):
            _, logits = _forward(policy, train["obs"][idx], train["masks"][idx])
            logp = th.log_softmax(logits, dim=1)
            loss = _loss(logp, train["cands"][idx], train["q"][idx], train["w"][idx])
            if ref_logp is not None:
                loss = loss + ecfg.kl_coef * th.nn.functional.kl_div(logp, ref_logp[idx], log_target=True,
                                                                     reduction="batchmean")
            opt.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(policy.parameters(), 1.0)
            opt.step()
        policy.set_training_mode(False)
        stats = {"epoch": epoch + 1, **_metrics(policy, train)}
        if ho_count:
            stats.update({f"holdout_{k}": v for k, v in _metrics(policy, held).items()})
            if stats["holdout_loss"] < kept[0]:
                kept = (stats["holdout_loss"], (copy.deepcopy(policy.state_dict()), dict(stats)))
        log.info("expert fit epoch %d: %s (%d states, %d held out)", epoch + 1,
                 ", ".join(f"{k} {v:.3f}" for k, v in stats.items() if k != "epoch"), n, ho_count)
    if kept[1] is not None:
        policy.load_state_dict(kept[1][0])
        stats = kept[1][1]
    return stats


def _reference_logp(reference: MaskableActorCriticPolicy | None, train: dict[str, th.Tensor], ecfg: ExpertConfig) -> Any:
    """The anchor's log-probabilities on the training states, or None without an anchor."""
    from harvestplan.learning.bc import _forward

    if reference is None or ecfg.kl_coef <= 0:
        return None
    reference.set_training_mode(False)
    obs, masks = train["obs"], train["masks"]
    with th.no_grad():
        return th.cat([th.log_softmax(_forward(reference, obs[i:i + 1024], masks[i:i + 1024])[1], dim=1)
                       for i in range(0, len(obs), 1024)])
