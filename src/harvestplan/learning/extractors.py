"""The two networks: the paper's flat self-attention extractor (Fig. 4) and a per-fruit attention policy.

Both read the flat observation of :mod:`harvestplan.learning.features`
(``[n_max * F fruit tokens | U global]``).

* :class:`PaperAttentionExtractor` follows Fig. 4 and Sec. 4.1.1: the flattened state goes
  through a fully connected layer + SELU; the hidden vector of length ``T * d`` is **cut
  into T tokens of size d** (``h.view(B, T, d)``: token ``t`` is hidden units
  ``t*d .. t*d + d - 1``); one self-attention layer (eq. 13, softmax of eq. 14 over the keys)
  relates the tokens; the attended tokens are flattened and go through a fully connected
  layer + SELU. SB3's heads then map the features to the action and value spaces
  (``net_arch=[]``). Its input size fixes ``n_max``.
* :class:`FruitAttentionPolicy` (the default): every fruit is a token (its own features and
  its exact timing relation to each arm of the deciding group), a few pre-norm transformer
  layers with padding masks (picked, invalid and padding fruits are not attended to), and
  one logit per (fruit, arm) pair from a shared pair head; the value comes from a pooled
  embedding (masked mean and max) plus the global vector. No positional encoding: permuting
  the fruits permutes the logits and leaves the value unchanged, and the same weights serve
  any number of fruits (:class:`FruitAttentionNet` takes any ``n``).

Defaults from Table 1 (gamma 0.95, lr 5e-4) live in :mod:`harvestplan.learning.config`.
"""

from __future__ import annotations

import math
from typing import Any

import torch as th
from gymnasium import spaces
from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, MlpExtractor
from torch import nn


class SelfAttention(nn.Module):
    """Single-head scaled dot-product self-attention (eq. 13-14). Input/output ``[B, T, d]``."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.q, self.k, self.v = nn.Linear(d, d), nn.Linear(d, d), nn.Linear(d, d)
        self.scale = 1.0 / math.sqrt(d)

    def forward(self, x: th.Tensor) -> th.Tensor:
        scores = th.matmul(self.q(x), self.k(x).transpose(-2, -1)) * self.scale  # [B, T, T], QK^T / sqrt(d_k)
        return th.matmul(th.softmax(scores, dim=-1), self.v(x))  # eq. 14 softmax over keys, times V


class PaperAttentionExtractor(BaseFeaturesExtractor):
    """Fig. 4: flat state -> Linear + SELU -> self-attention over T tokens of size d -> Linear + SELU.

    Args:
        observation_space: Flat ``Box`` of the observation.
        num_tokens: ``T``, tokens the hidden vector is cut into.
        token_dim: ``d``, size of each token (hidden width ``T * d``).
        features_dim: Output width.
    """

    def __init__(self, observation_space: spaces.Box, num_tokens: int = 16, token_dim: int = 16,
                 features_dim: int = 256) -> None:
        super().__init__(observation_space, features_dim)
        in_dim = int(observation_space.shape[0])
        self.num_tokens, self.token_dim = num_tokens, token_dim
        self.fc_in = nn.Sequential(nn.Linear(in_dim, num_tokens * token_dim), nn.SELU())
        self.attn = SelfAttention(token_dim)
        self.fc_out = nn.Sequential(nn.Linear(num_tokens * token_dim, features_dim), nn.SELU())

    def forward(self, obs: th.Tensor) -> th.Tensor:
        h = self.fc_in(obs).view(-1, self.num_tokens, self.token_dim)  # [B, T, d]: consecutive hidden units
        return self.fc_out(self.attn(h).flatten(1))


def _block(d: int, heads: int, ff: int) -> nn.TransformerEncoderLayer:
    """Pre-norm transformer layer (masked multi-head attention + feed-forward, both residual).

    ``nn.TransformerEncoderLayer`` takes PyTorch's fused inference path under ``inference_mode``.
    """
    return nn.TransformerEncoderLayer(d, heads, ff, dropout=0.0, activation="relu", batch_first=True,
                                      norm_first=True)


class FruitAttentionNet(nn.Module):
    """The per-fruit network; any number of fruits ``n``.

    Args:
        fruit_feat: ``F``, columns per token (see ``FeatureLayout.fruit_feat``).
        pair_offset: First pair column in a token.
        pair_feat: Columns per (fruit, arm) pair.
        max_arms: Arm slots per group.
        global_feat: ``U``, length of the global vector.
        d_model, num_layers, num_heads: Transformer size.
    """

    def __init__(self, fruit_feat: int, pair_offset: int, pair_feat: int, max_arms: int, global_feat: int,
                 d_model: int = 64, num_layers: int = 2, num_heads: int = 4) -> None:
        super().__init__()
        self.F, self.p0, self.P, self.A, self.U = fruit_feat, pair_offset, pair_feat, max_arms, global_feat
        self.d = d_model
        self.embed = nn.Linear(fruit_feat, d_model)
        self.glob = nn.Linear(global_feat, d_model)
        self.blocks = nn.ModuleList([_block(d_model, num_heads, 2 * d_model) for _ in range(num_layers)])
        self.norm = nn.LayerNorm(d_model)
        self.pair_head = nn.Sequential(nn.Linear(d_model + pair_feat + max_arms, d_model), nn.ReLU(),
                                       nn.Linear(d_model, 1))
        self.value_latent = nn.Sequential(nn.Linear(3 * d_model, d_model), nn.ReLU())
        self.register_buffer("arm_eye", th.eye(max_arms), persistent=False)
        self.arm_eye: th.Tensor

    def layers(self) -> list[nn.TransformerEncoderLayer]:
        """The attention layers, in order."""
        out = [blk for blk in self.blocks if isinstance(blk, nn.TransformerEncoderLayer)]
        if len(out) != len(self.blocks):
            raise TypeError("FruitAttentionNet.blocks holds a module that is not a TransformerEncoderLayer")
        return out

    def forward(self, tokens: th.Tensor, glob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Pair logits and value latent.

        Args:
            tokens: ``[B, n, F]``.
            glob: ``[B, U]``.

        Returns:
            ``(logits [B, n * max_arms] fruit-major, value latent [B, d_model])``.
        """
        x, pad, g = self.encode(tokens, glob)
        keep = (~pad).unsqueeze(-1).to(x.dtype)
        mean = (x * keep).sum(1) / keep.sum(1).clamp(min=1.0)
        mx = x.masked_fill(pad.unsqueeze(-1), -1e4).max(1).values
        return self.pair_logits(x, tokens), self.value_latent(th.cat([mean, mx, g], dim=-1))

    def encode(self, tokens: th.Tensor, glob: th.Tensor, pad: th.Tensor | None = None) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Token embeddings after the attention layers ``[B, n, d]``, the padding mask ``[B, n]`` and ``glob(g)``.

        Tokens that are padding, picked or invalid are masked from attention. Under
        ``no_grad``/``inference_mode`` in eval mode the layers run PyTorch's fused kernel.
        """
        B, n, _ = tokens.shape
        if pad is None:
            pad = ~((tokens[..., 0] > 0.5) & (tokens[..., 1] < 0.5))  # not (present and not done)
            pad = pad & ~(pad.all(dim=1, keepdim=True) & (th.arange(n, device=tokens.device) == 0))  # never all masked
        g = self.glob(glob)
        x = self.embed(tokens) + g.unsqueeze(1)
        fused = not self.training and not th.is_grad_enabled()
        for blk in self.layers():
            x = _fused_layer(blk, x, pad) if fused else blk(x, src_key_padding_mask=pad)
        return self.norm(x), pad, g

    def pair_logits(self, x: th.Tensor, tokens: th.Tensor) -> th.Tensor:
        """One logit per (fruit, arm slot), ``[B, n * max_arms]`` fruit-major."""
        B, n, _ = tokens.shape
        pair = tokens[..., self.p0:self.p0 + self.A * self.P].reshape(B, n, self.A, self.P)
        eye = self.arm_eye.expand(B, n, self.A, self.A)
        h = th.cat([x.unsqueeze(2).expand(B, n, self.A, self.d), pair, eye], dim=-1)
        return self.pair_head(h).reshape(B, n * self.A)


def _fused_layer(blk: nn.TransformerEncoderLayer, x: th.Tensor, pad: th.Tensor) -> th.Tensor:
    """The fused inference kernel ``nn.TransformerEncoderLayer`` itself uses, without its Python checks."""
    mask, mask_type = (None, None) if not bool(pad.any()) else blk.self_attn.merge_masks(None, pad, x)
    a = blk.self_attn
    return th._transformer_encoder_layer_fwd(
        x, a.embed_dim, a.num_heads, a.in_proj_weight, a.in_proj_bias, a.out_proj.weight, a.out_proj.bias,
        blk.activation_relu_or_gelu == 2, blk.norm_first, blk.norm1.eps, blk.norm1.weight, blk.norm1.bias,
        blk.norm2.weight, blk.norm2.bias, blk.linear1.weight, blk.linear1.bias, blk.linear2.weight,
        blk.linear2.bias, mask, mask_type)


class FruitAttentionExtractor(BaseFeaturesExtractor):
    """SB3 wrapper of :class:`FruitAttentionNet`: features = ``[logits (n_max*A) | value latent (d)]``."""

    def __init__(self, observation_space: spaces.Box, n_max: int, fruit_feat: int, pair_offset: int, pair_feat: int,
                 max_arms: int, global_feat: int, d_model: int = 64, num_layers: int = 2, num_heads: int = 4) -> None:
        super().__init__(observation_space, n_max * max_arms + d_model)
        if observation_space.shape[0] != n_max * fruit_feat + global_feat:
            raise ValueError(f"observation length {observation_space.shape[0]} != n_max*F + U = "
                             f"{n_max}*{fruit_feat} + {global_feat}")
        self.n_max, self.F = n_max, fruit_feat
        self.net = FruitAttentionNet(fruit_feat, pair_offset, pair_feat, max_arms, global_feat,
                                     d_model, num_layers, num_heads)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        k = self.n_max * self.F
        logits, latent = self.net(obs[:, :k].reshape(-1, self.n_max, self.F), obs[:, k:])
        return th.cat([logits, latent], dim=1)


class _SplitHeads(MlpExtractor):
    """SB3's MlpExtractor without layers: the pi latent is the pair logits, the vf latent the pooled vector."""

    def __init__(self, num_logits: int, d_model: int) -> None:
        super().__init__(num_logits + d_model, [], nn.ReLU, "cpu")  # empty policy_net / value_net: no weights
        self.k = num_logits
        self.latent_dim_pi, self.latent_dim_vf = num_logits, d_model

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return features[:, :self.k], features[:, self.k:]

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return features[:, :self.k]

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return features[:, self.k:]


class FruitAttentionPolicy(MaskableActorCriticPolicy):
    """MaskableActorCriticPolicy whose action logits come per token (one per (fruit, arm) pair).

    ``features_extractor_kwargs`` must carry the layout (``n_max, fruit_feat, pair_offset,
    pair_feat, max_arms, global_feat``) and may set ``d_model, num_layers, num_heads``.
    The action head is the identity on the per-pair logits; the value head is a linear layer
    on the pooled latent.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, lr_schedule: Any,
                 **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", FruitAttentionExtractor)
        kwargs["net_arch"] = []
        kwargs["ortho_init"] = False
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build_mlp_extractor(self) -> None:
        fe = self.features_extractor_kwargs
        d = int(fe.get("d_model", 64))
        self.mlp_extractor = _SplitHeads(int(fe["n_max"]) * int(fe["max_arms"]), d)

    def _build(self, lr_schedule: Any) -> None:
        self._build_mlp_extractor()
        self.action_net = nn.Identity()
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)
        opts: dict[str, Any] = {"lr": lr_schedule(1), **self.optimizer_kwargs}
        self.optimizer = self.optimizer_class(self.parameters(), **opts)

    @property
    def fruit_net(self) -> FruitAttentionNet:
        """The order-free core network (for planners that feed it any number of fruits)."""
        fe = self.features_extractor
        if not isinstance(fe, FruitAttentionExtractor):
            raise TypeError(f"FruitAttentionPolicy has features extractor {type(fe).__name__}, not FruitAttentionExtractor")
        return fe.net


NETWORKS = ("fruit_attention", "paper")


def policy_spec(network: str, layout: dict[str, int],
                net_kwargs: dict[str, Any]) -> tuple[type[MaskableActorCriticPolicy], dict[str, Any]]:
    """``(policy class, policy_kwargs)`` for MaskablePPO for a network name (``NETWORKS``)."""
    if network == "fruit_attention":
        fe = {k: int(layout[k]) for k in ("n_max", "fruit_feat", "pair_offset", "pair_feat", "max_arms", "global_feat")}
        fe.update({k: int(v) for k, v in net_kwargs.items() if k in ("d_model", "num_layers", "num_heads")})
        return FruitAttentionPolicy, {"features_extractor_kwargs": fe}
    if network == "paper":
        fe = {k: int(v) for k, v in net_kwargs.items() if k in ("num_tokens", "token_dim", "features_dim")}
        return MaskableActorCriticPolicy, {"features_extractor_class": PaperAttentionExtractor,
                                           "features_extractor_kwargs": fe, "net_arch": [],
                                           "activation_fn": nn.SELU}
    raise ValueError(f"unknown network {network!r}; choose one of {list(NETWORKS)}")
