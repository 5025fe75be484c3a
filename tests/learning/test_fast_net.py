"""The compiled forward of the per-fruit net: the PyTorch net's logits, the same ppo plans, fresh weights, its
summation order."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import harvestplan.learning.policy_planner as pp
from harvestplan.learning.extractors import FruitAttentionNet
from harvestplan.learning.fast_net import CompiledFruitNet, _attention, _linear, _pair_head
from harvestplan.planners.registry import get_planner
from harvestplan.scene.generators import make_scene
from harvestplan.util.jit import njit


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


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.int32), b.view(np.int32))


@pytest.mark.parametrize("k,kk,jj", [(1, 3, 5), (4, 8, 16), (7, 22, 64), (13, 65, 33), (40, 64, 192)])
def test_linear_adds_each_outputs_terms_one_at_a_time_in_input_order(k, kk, jj):
    """The blocked product is bit for bit ``b + x_0 w_0 + x_1 w_1 + ...`` (float32, one rounding per step)."""
    rng = np.random.default_rng(k)
    x, w, b = (rng.standard_normal(s).astype(np.float32) for s in ((k, kk), (kk, jj), (jj,)))
    ref = np.broadcast_to(b, (k, jj)).copy()
    for c in range(kk):
        ref = ref + x[:, c:c + 1] * w[c]
    out = np.empty((k, jj), np.float32)
    _linear(x, w, b, out)
    assert _same_bits(out, ref)


@njit(cache=False)
def _attention_by_dot_products(qkv: np.ndarray, heads: int, out: np.ndarray) -> None:
    """The attention as the forward computed it before session 8: each output a dot product, term by term."""
    k, d = qkv.shape[0], out.shape[1]
    dh = d // heads
    scale = np.float32(1.0 / np.sqrt(dh))
    for h in range(heads):
        for i in range(k):
            s = np.empty(k, np.float32)
            for j in range(k):
                acc = np.float32(0.0)
                for c in range(dh):
                    acc += (qkv[i, h * dh + c] * scale) * qkv[j, d + h * dh + c]
                s[j] = acc
            mx = s.max()
            tot = np.float32(0.0)
            for j in range(k):
                s[j] = np.exp(s[j] - mx)
                tot += s[j]
            for c in range(dh):
                acc = np.float32(0.0)
                for j in range(k):
                    acc += s[j] * qkv[j, 2 * d + h * dh + c]
                out[i, h * dh + c] = acc * (np.float32(1.0) / tot)


@pytest.mark.parametrize("k,heads", [(1, 1), (5, 2), (40, 4)])
def test_attention_equals_its_dot_product_form_bit_for_bit(k, heads):
    """Scores and the value sums through the blocked product give the same float32 bits as plain dot products."""
    qkv = np.random.default_rng(k).standard_normal((k, 3 * 16)).astype(np.float32)
    got, ref = np.empty((k, 16), np.float32), np.empty((k, 16), np.float32)
    _attention(qkv, heads, got)
    _attention_by_dot_products(qkv, heads, ref)
    assert _same_bits(got, ref)


def test_pair_head_sums_each_hidden_unit_in_input_order():
    """The pair head's hidden units and output are bit for bit the term-by-term sums."""
    rng = np.random.default_rng(5)
    k, d, pf, arms, dh = 6, 8, 5, 2, 12
    f32 = np.float32
    h, t32 = rng.standard_normal((k, d)).astype(f32), rng.standard_normal((k, 30)).astype(f32)
    hx_w, hp_w = rng.standard_normal((d, dh)).astype(f32), rng.standard_normal((pf, dh)).astype(f32)
    ha_w, h_b, out_w = (rng.standard_normal(s).astype(f32) for s in ((arms, dh), (dh,), (dh,)))
    got = np.empty((k, arms), f32)
    _pair_head(h, t32, 3, pf, hx_w, hp_w, ha_w, h_b, out_w, 0.25, got)
    base = np.broadcast_to(h_b, (k, dh)).copy()
    for c in range(d):
        base = base + h[:, c:c + 1] * hx_w[c]
    for i in range(k):
        for a in range(arms):
            z = base[i] + ha_w[a]
            for c in range(pf):
                z = z + t32[i, 3 + a * pf + c] * hp_w[c]
            acc = f32(0.25)
            for j in range(dh):
                if z[j] > 0:
                    acc = f32(acc + z[j] * out_w[j])
            assert got[i, a].view(np.int32) == acc.view(np.int32)
