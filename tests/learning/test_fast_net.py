"""The compiled forward of the per-fruit net: the PyTorch net's logits, the same ppo plans, fresh weights."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import harvestplan.learning.policy_planner as pp
from harvestplan.learning.extractors import FruitAttentionNet
from harvestplan.learning.fast_net import CompiledFruitNet
from harvestplan.planners.registry import get_planner
from harvestplan.scene.generators import make_scene


def _torch_logits(net: FruitAttentionNet, tok: np.ndarray, rows: np.ndarray, glob: np.ndarray) -> np.ndarray:
    with torch.inference_mode():
        tk = torch.as_tensor(tok[None, rows], dtype=torch.float32)
        x, _, _ = net.encode(tk, torch.as_tensor(glob[None], dtype=torch.float32))
        return net.pair_logits(x, tk).numpy().reshape(len(rows), net.A)


@pytest.mark.parametrize("layers,heads,k", [(1, 2, 1), (2, 4, 7), (3, 2, 30)])
def test_logits_match_pytorch(layers, heads, k):
    """Logits equal the PyTorch net's (eval mode) to float32 rounding, for any token count and size."""
    torch.manual_seed(layers)
    net = FruitAttentionNet(22, 12, 5, 2, 21, d_model=16, num_layers=layers, num_heads=heads).eval()
    rng = np.random.default_rng(k)
    tok = rng.random((40, 22))
    tok[:, 0], tok[:, 1] = 1.0, 0.0
    rows = np.sort(rng.choice(40, size=k, replace=False))
    glob = rng.random(21)
    ref = _torch_logits(net, tok, rows, glob)
    got = CompiledFruitNet(net).logits(tok, rows, glob)
    assert got.shape == (k, 2)
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-5)


def test_masked_tokens_are_left_out_as_pytorch_masks_them():
    """Attention over the chosen rows equals PyTorch's padding mask over the whole token set."""
    torch.manual_seed(0)
    net = FruitAttentionNet(22, 12, 5, 2, 21, d_model=16, num_layers=2, num_heads=2).eval()
    rng = np.random.default_rng(3)
    tok = rng.random((12, 22))
    tok[:, 0] = 1.0
    tok[:, 1] = (np.arange(12) % 3 == 0).astype(float)  # every third fruit is done: masked out
    rows = np.flatnonzero(tok[:, 1] < 0.5)
    glob = rng.random(21)
    with torch.inference_mode():
        tk = torch.as_tensor(tok[None], dtype=torch.float32)
        x, _, _ = net.encode(tk, torch.as_tensor(glob[None], dtype=torch.float32))
        ref = net.pair_logits(x, tk).numpy().reshape(12, 2)[rows]
    np.testing.assert_allclose(CompiledFruitNet(net).logits(tok, rows, glob), ref, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("n,max_tokens", [(25, None), (40, 12)])
def test_ppo_plans_equal_the_pytorch_path(monkeypatch, paper, n, max_tokens):
    """The shipped policy gives the same plan through the compiled forward as through PyTorch (and the token limit)."""
    sc = make_scene(paper, n, np.random.default_rng([11, n]), "clumps")
    kw = {} if max_tokens is None else {"max_tokens": max_tokens}
    fast = get_planner("ppo", **kw).solve(paper, sc, seed=0)
    monkeypatch.setattr(pp, "compiled_available", lambda: False)
    slow = get_planner("ppo", **kw).solve(paper, sc, seed=0)
    assert fast.plan == slow.plan and fast.result.makespan_s == slow.result.makespan_s


def test_runner_recompiles_after_the_weights_change(paper, scene25):
    """A runner whose policy is trained further scores with the new weights, not a stale copy."""
    from harvestplan.learning.policy_files import build_policy, load_policy
    from harvestplan.learning.policy_planner import PolicyRunner
    from harvestplan.sim.simulator import Simulator

    module, meta = load_policy(None)
    policy = build_policy(meta)
    policy.load_state_dict(module.state_dict())
    policy.set_training_mode(False)
    runner = PolicyRunner(policy, meta, paper)
    sim = Simulator(paper, scene25.public(), record_trace=False)
    before = runner.logits([sim], scene25.observed_m)
    with torch.no_grad():
        policy.fruit_net.pair_head[2].bias.add_(1.0)  # in place, as an optimizer step
    after = runner.logits([sim], scene25.observed_m)
    ok = np.isfinite(before)
    np.testing.assert_allclose(after[ok], before[ok] + 1.0, rtol=1e-5, atol=1e-4)
