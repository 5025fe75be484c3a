"""The two networks: shapes, masks, and the per-fruit network's indifference to fruit order."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces

from harvestplan.learning.extractors import FruitAttentionNet, PaperAttentionExtractor, policy_spec
from harvestplan.learning.features import FeatureLayout


def _tokens(lay: FeatureLayout, n: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    tok = torch.rand(1, n, lay.fruit_feat, generator=g)
    tok[..., 0], tok[..., 1] = 1.0, 0.0
    return tok, torch.rand(1, lay.global_feat, generator=g)


def test_fruit_net_is_permutation_equivariant(paper):
    """Permuting fruits permutes the pair logits and leaves the value latent unchanged."""
    lay = FeatureLayout.for_robot(paper, 20)
    net = FruitAttentionNet(lay.fruit_feat, lay.pair_offset, 5, lay.max_arms, lay.global_feat, 16, 2, 2).eval()
    tok, glob = _tokens(lay, 20)
    perm = torch.randperm(20, generator=torch.Generator().manual_seed(1))
    l1, v1 = net(tok, glob)
    l2, v2 = net(tok[:, perm], glob)
    torch.testing.assert_close(l1.view(20, -1)[perm], l2.view(20, -1), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(v1, v2, atol=1e-5, rtol=1e-5)


def test_fruit_net_serves_any_number_of_fruits_and_ignores_done_ones(paper):
    """The same weights take 7 or 40 tokens, and done or padding tokens do not change the others' logits."""
    lay = FeatureLayout.for_robot(paper, 40)
    net = FruitAttentionNet(lay.fruit_feat, lay.pair_offset, 5, lay.max_arms, lay.global_feat, 16, 1, 2).eval()
    tok, glob = _tokens(lay, 40)
    assert net(tok[:, :7], glob)[0].shape == (1, 7 * lay.max_arms)
    padded = torch.cat([tok[:, :7], torch.zeros(1, 5, lay.fruit_feat)], dim=1)
    with torch.no_grad():
        torch.testing.assert_close(net(padded, glob)[0][:, :7 * lay.max_arms], net(tok[:, :7], glob)[0], atol=1e-5, rtol=1e-5)
        fused = net.pair_logits(net.encode(padded, glob)[0], padded)
    net.train()
    torch.testing.assert_close(fused, net(padded, glob)[0].detach(), atol=1e-5, rtol=1e-5)


def test_paper_extractor_cuts_the_hidden_vector_into_tokens():
    """Fig. 4: Linear+SELU to T*d, T tokens of size d through self-attention, Linear+SELU out."""
    ext = PaperAttentionExtractor(spaces.Box(-1, 1, (30,), np.float32), num_tokens=4, token_dim=8, features_dim=12)
    assert ext.fc_in[0].out_features == 32 and ext.attn.q.in_features == 8
    assert ext(torch.rand(3, 30)).shape == (3, 12)


@pytest.mark.parametrize("network", ["fruit_attention", "paper"])
def test_policies_respect_masks(paper, network):
    """Both SB3 policies only ever sample unmasked actions."""
    lay = FeatureLayout.for_robot(paper, 10)
    cls, kw = policy_spec(network, lay.to_dict(), {"d_model": 16, "num_heads": 2, "num_tokens": 4, "token_dim": 4})
    pol = cls(spaces.Box(-np.inf, np.inf, (lay.obs_dim,), np.float32), spaces.Discrete(lay.num_actions), lambda _: 1e-3, **kw)
    mask = np.zeros((16, lay.num_actions), bool)
    mask[:, [3, 7]] = True
    actions, values, _ = pol(torch.rand(16, lay.obs_dim), action_masks=mask)
    assert set(actions.tolist()) <= {3, 7} and values.shape == (16, 1)


def test_unknown_network():
    """An unknown network name is refused."""
    with pytest.raises(ValueError):
        policy_spec("mlp", {}, {})
