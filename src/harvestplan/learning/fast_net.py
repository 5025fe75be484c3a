"""The per-fruit network's forward pass for one decision, compiled (the planners' hot path).

:class:`harvestplan.learning.extractors.FruitAttentionNet` in PyTorch costs about 1 ms per
decision on one core of the project's machine, almost all of it per-operator dispatch: a
decision is tiny (at most ``n_max`` tokens of width 64, two layers), so the ~40 ATen calls,
not the arithmetic, set the price. :class:`CompiledFruitNet` runs the same forward for one
state as one numba call on float32 weights copied from the module:

* token embedding plus the global embedding; per layer (pre-norm, as
  ``nn.TransformerEncoderLayer(norm_first=True)``): LayerNorm, multi-head self-attention over
  the state's **active** tokens only (what the padding mask of the PyTorch net leaves), the
  residual, LayerNorm, the ReLU feed-forward, the residual; the final LayerNorm;
* the pair head ``Linear([x_i | pair_ia | onehot_a]) -> ReLU -> Linear`` with its first layer
  split by input block, so ``x_i``'s part is computed once per fruit rather than per arm (the
  same sum, grouped differently).

Shapes: tokens ``[k, F]`` (the rows of the state's active fruits), global ``[U]``, logits
``[k, max_arms]``. Results equal the PyTorch net's to float32 rounding (about 1e-6 relative:
the sums run in another order); ``tests/learning/test_fast_net.py`` checks the logits and that
the ``ppo`` plans are the same.

Every sum adds its terms one at a time, in a fixed order, in float32 (no fast-math, no fused
multiply-add), so how the loops are blocked never changes a bit: :func:`_linear` works on four
rows and four inputs per pass and the attention's value sums go through it (session 8: the
forward at 40 tokens from 0.35 to 0.17 ms, the logits of 2283 ppo states unchanged bit for
bit, docs/benchmarks.md "Planning service"); the tests check each kernel against its
term-by-term form.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from harvestplan.util.jit import compiled, njit

if TYPE_CHECKING:
    import torch as th

    from harvestplan.learning.extractors import FruitAttentionNet


@njit(cache=True)
def _linear(x: np.ndarray, w_t: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out [k, J] = x [k, K] @ w_t [K, J] + b [J]``.

    Every output is ``b[j]`` plus its ``K`` terms added one at a time in the order of the inputs
    (float32, rounded after each addition, no fused multiply-add; ``tests/learning/test_fast_net.py``
    checks it bit for bit against that loop). The blocking does not change that: four rows and
    four inputs per pass, each output's four terms as the chain ``((o + x_c w_c) + x_c+1 w_c+1) + ...``,
    the inner loop along J vectorised; an output row is loaded and stored once per four terms
    (the one-term loop was bound by those stores; 2-3x slower).
    """
    k, kk = x.shape
    jj = w_t.shape[1]
    for i in range(k):
        for j in range(jj):
            out[i, j] = b[j]
    c4 = kk - kk % 4
    i0 = 0
    while i0 + 4 <= k:
        o0, o1, o2, o3 = out[i0], out[i0 + 1], out[i0 + 2], out[i0 + 3]
        x0, x1, x2, x3 = x[i0], x[i0 + 1], x[i0 + 2], x[i0 + 3]
        for c in range(0, c4, 4):
            wa, wb, wc, wd = w_t[c], w_t[c + 1], w_t[c + 2], w_t[c + 3]
            a0, b0, c0, d0 = x0[c], x0[c + 1], x0[c + 2], x0[c + 3]
            a1, b1, c1, d1 = x1[c], x1[c + 1], x1[c + 2], x1[c + 3]
            a2, b2, c2, d2 = x2[c], x2[c + 1], x2[c + 2], x2[c + 3]
            a3, b3, c3, d3 = x3[c], x3[c + 1], x3[c + 2], x3[c + 3]
            for j in range(jj):
                p, q, r, s = wa[j], wb[j], wc[j], wd[j]
                o0[j] = o0[j] + a0 * p + b0 * q + c0 * r + d0 * s
                o1[j] = o1[j] + a1 * p + b1 * q + c1 * r + d1 * s
                o2[j] = o2[j] + a2 * p + b2 * q + c2 * r + d2 * s
                o3[j] = o3[j] + a3 * p + b3 * q + c3 * r + d3 * s
        i0 += 4
    for i in range(k):
        oi, xi = out[i], x[i]
        for c in range(0 if i >= i0 else c4, kk):  # the rows past the blocks, and every row's last K mod 4 inputs
            xc, wr = xi[c], w_t[c]
            for j in range(jj):
                oi[j] += xc * wr[j]


@njit(cache=True)
def _layer_norm(x: np.ndarray, w: np.ndarray, b: np.ndarray, eps: float, out: np.ndarray) -> None:
    """Row-wise LayerNorm of ``x [k, d]`` (biased variance, as PyTorch)."""
    k, d = x.shape
    for i in range(k):
        m = np.float32(0.0)
        for j in range(d):
            m += x[i, j]
        m /= d
        v = np.float32(0.0)
        for j in range(d):
            t = x[i, j] - m
            v += t * t
        r = np.float32(1.0) / np.sqrt(v / d + np.float32(eps))
        for j in range(d):
            out[i, j] = (x[i, j] - m) * r * w[j] + b[j]


@njit(cache=True)
def _attention(qkv: np.ndarray, heads: int, out: np.ndarray) -> None:
    """Multi-head scaled dot-product attention of ``qkv [k, 3d]`` (q | k | v) into ``out [k, d]`` (eq. 13-14).

    Per head: scores ``S = (Q / sqrt(d_h)) K^T`` by :func:`_linear`, each row's softmax
    numerator ``exp(S_ij - max_j S_ij)`` and its sum, then ``(E V) / sum`` with ``E V`` by
    :func:`_linear` too (each output the sum over ``j`` in order, from 0: the same float32 steps
    as a dot product of the row with a column of ``V``).
    """
    k = qkv.shape[0]
    d = out.shape[1]
    dh = d // heads
    scale = np.float32(1.0 / math.sqrt(dh))
    q = np.empty((k, dh), np.float32)
    kt = np.empty((dh, k), np.float32)
    v = np.empty((k, dh), np.float32)
    zero = np.zeros(max(k, dh), np.float32)
    s = np.empty((k, k), np.float32)
    ev = np.empty((k, dh), np.float32)
    inv = np.empty(k, np.float32)
    for h in range(heads):
        q0, k0, v0 = h * dh, d + h * dh, 2 * d + h * dh
        for j in range(k):
            for c in range(dh):
                q[j, c] = qkv[j, q0 + c] * scale
                kt[c, j] = qkv[j, k0 + c]
                v[j, c] = qkv[j, v0 + c]
        _linear(q, kt, zero[:k], s)
        for i in range(k):
            si = s[i]
            mx = si[0]
            for j in range(1, k):
                mx = max(mx, si[j])
            tot = np.float32(0.0)
            for j in range(k):
                e = np.exp(si[j] - mx)
                si[j] = e
                tot += e
            inv[i] = np.float32(1.0) / tot
        _linear(s, v, zero[:dh], ev)
        for i in range(k):
            for c in range(dh):
                out[i, q0 + c] = ev[i, c] * inv[i]


@njit(cache=True)
def _add_into(x: np.ndarray, y: np.ndarray, relu: bool) -> None:
    """``x += y`` row-wise (``y`` may have one row, broadcast); ``relu``: then ``x = max(x, 0)``."""
    k, d = x.shape
    one = y.shape[0] == 1
    for i in range(k):
        r = 0 if one else i
        for j in range(d):
            v = x[i, j] + y[r, j]
            x[i, j] = max(v, np.float32(0.0)) if relu else v


@njit(cache=True)
def _block(x: np.ndarray, layer: int, ln1: np.ndarray, qkv_w: np.ndarray, qkv_b: np.ndarray, o_w: np.ndarray,
           o_b: np.ndarray, ln2: np.ndarray, ff1_w: np.ndarray, ff1_b: np.ndarray, ff2_w: np.ndarray,
           ff2_b: np.ndarray, eps: np.ndarray, heads: int) -> None:
    """One pre-norm transformer layer on ``x [k, d]`` in place: ``x += SA(LN1(x)); x += FF(LN2(x))``."""
    k, d = x.shape
    h = np.empty((k, d), np.float32)
    qkv = np.empty((k, 3 * d), np.float32)
    att = np.empty((k, d), np.float32)
    ff = np.empty((k, ff1_w.shape[2]), np.float32)
    zero = np.zeros((1, ff.shape[1]), np.float32)
    _layer_norm(x, ln1[layer, 0], ln1[layer, 1], eps[layer, 0], h)
    _linear(h, qkv_w[layer], qkv_b[layer], qkv)
    _attention(qkv, heads, att)
    _linear(att, o_w[layer], o_b[layer], h)
    _add_into(x, h, False)
    _layer_norm(x, ln2[layer, 0], ln2[layer, 1], eps[layer, 1], h)
    _linear(h, ff1_w[layer], ff1_b[layer], ff)
    _add_into(ff, zero, True)
    _linear(ff, ff2_w[layer], ff2_b[layer], h)
    _add_into(x, h, False)


@njit(cache=True)
def _pair_head(h: np.ndarray, t32: np.ndarray, p0: int, pf: int, hx_w: np.ndarray, hp_w: np.ndarray,
               ha_w: np.ndarray, h_b: np.ndarray, out_w: np.ndarray, out_b: float, logits: np.ndarray) -> None:
    """``logits[i, a] = w2 . relu(Wx h_i + Wp pair_ia + Wa e_a + b1) + b2`` (the pair head, split by input block)."""
    k = h.shape[0]
    dh = h_b.shape[0]
    base = np.empty((k, dh), np.float32)
    z = np.empty(dh, np.float32)
    _linear(h, hx_w, h_b, base)
    for i in range(k):
        for a in range(ha_w.shape[0]):
            for j in range(dh):  # the hidden layer along j (vectorised), each z_j summed in the order of c
                z[j] = base[i, j] + ha_w[a, j]
            for c in range(pf):
                t = t32[i, p0 + a * pf + c]
                for j in range(dh):
                    z[j] += t * hp_w[c, j]
            acc = np.float32(out_b)
            for j in range(dh):
                if z[j] > 0.0:
                    acc += z[j] * out_w[j]
            logits[i, a] = acc


@njit(cache=True)
def _forward(tok: np.ndarray, rows: np.ndarray, glob: np.ndarray, emb_w: np.ndarray, emb_b: np.ndarray,
             glob_w: np.ndarray, glob_b: np.ndarray, ln1: np.ndarray, qkv_w: np.ndarray, qkv_b: np.ndarray,
             o_w: np.ndarray, o_b: np.ndarray, ln2: np.ndarray, ff1_w: np.ndarray, ff1_b: np.ndarray,
             ff2_w: np.ndarray, ff2_b: np.ndarray, lnf: np.ndarray, eps: np.ndarray, heads: int, p0: int, pf: int,
             hx_w: np.ndarray, hp_w: np.ndarray, ha_w: np.ndarray, h_b: np.ndarray, out_w: np.ndarray,
             out_b: float, logits: np.ndarray) -> None:
    """Logits ``[len(rows), A]`` of the tokens ``tok[rows]`` (float64 features, cast to float32 as the net does)."""
    k = rows.shape[0]
    t32 = np.empty((k, tok.shape[1]), np.float32)
    for i in range(k):
        for c in range(tok.shape[1]):
            t32[i, c] = np.float32(tok[rows[i], c])
    g32 = np.empty((1, glob.shape[0]), np.float32)
    for c in range(glob.shape[0]):
        g32[0, c] = np.float32(glob[c])
    gv = np.empty((1, emb_w.shape[1]), np.float32)
    _linear(g32, glob_w, glob_b, gv)
    x = np.empty((k, emb_w.shape[1]), np.float32)
    _linear(t32, emb_w, emb_b, x)
    _add_into(x, gv, False)
    for layer in range(qkv_w.shape[0]):
        _block(x, layer, ln1, qkv_w, qkv_b, o_w, o_b, ln2, ff1_w, ff1_b, ff2_w, ff2_b, eps, heads)
    h = np.empty_like(x)
    _layer_norm(x, lnf[0], lnf[1], eps[qkv_w.shape[0], 0], h)
    _pair_head(h, t32, p0, pf, hx_w, hp_w, ha_w, h_b, out_w, out_b, logits)


def compiled_available() -> bool:
    """True when numba compiles the forward (:func:`harvestplan.util.jit.compiled`); else the planners run PyTorch."""
    return compiled()


class CompiledFruitNet:
    """Float32 copy of a :class:`FruitAttentionNet`'s weights and its compiled one-state forward.

    Args:
        net: The PyTorch network (eval mode; its weights are copied, later changes are not seen).

    Example:
        >>> fast = CompiledFruitNet(policy.fruit_net)
        >>> lg = fast.logits(tokens, rows, glob)     # [len(rows), max_arms]
    """

    def __init__(self, net: FruitAttentionNet) -> None:
        from torch import nn

        def f32(t: th.Tensor) -> np.ndarray:
            return np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32)

        blocks = net.layers()
        self.heads = int(blocks[0].self_attn.num_heads)
        self.p0, self.pf, self.arms, d = int(net.p0), int(net.P), int(net.A), int(net.d)
        self.emb_w, self.emb_b = f32(net.embed.weight.T), f32(net.embed.bias)
        self.glob_w, self.glob_b = f32(net.glob.weight.T), f32(net.glob.bias)
        self.ln1 = np.stack([np.stack([f32(b.norm1.weight), f32(b.norm1.bias)]) for b in blocks])
        self.ln2 = np.stack([np.stack([f32(b.norm2.weight), f32(b.norm2.bias)]) for b in blocks])
        self.qkv_w = np.stack([f32(b.self_attn.in_proj_weight.T) for b in blocks])
        self.qkv_b = np.stack([f32(b.self_attn.in_proj_bias) for b in blocks])
        self.o_w = np.stack([f32(b.self_attn.out_proj.weight.T) for b in blocks])
        self.o_b = np.stack([f32(b.self_attn.out_proj.bias) for b in blocks])
        self.ff1_w = np.stack([f32(b.linear1.weight.T) for b in blocks])
        self.ff1_b = np.stack([f32(b.linear1.bias) for b in blocks])
        self.ff2_w = np.stack([f32(b.linear2.weight.T) for b in blocks])
        self.ff2_b = np.stack([f32(b.linear2.bias) for b in blocks])
        self.lnf = np.stack([f32(net.norm.weight), f32(net.norm.bias)])
        self.eps = np.array([[b.norm1.eps, b.norm2.eps] for b in blocks] + [[net.norm.eps, net.norm.eps]], np.float64)
        w1, w2 = net.pair_head[0], net.pair_head[2]
        if not (isinstance(w1, nn.Linear) and isinstance(w2, nn.Linear)):
            raise TypeError("FruitAttentionNet.pair_head must be Linear, ReLU, Linear")
        w1t = f32(w1.weight.T)  # [d + P + A, hidden]
        self.hx_w, self.hp_w = np.ascontiguousarray(w1t[:d]), np.ascontiguousarray(w1t[d:d + self.pf])
        self.ha_w, self.h_b = np.ascontiguousarray(w1t[d + self.pf:]), f32(w1.bias)
        self.out_w, self.out_b = f32(w2.weight[0]), float(w2.bias.detach()[0])

    def logits(self, tokens: np.ndarray, rows: np.ndarray, glob: np.ndarray) -> np.ndarray:
        """Pair logits ``[len(rows), max_arms]`` (float32) of the fruits ``rows`` of ``tokens [n, F]``.

        ``rows`` must be the state's active fruits (present, not done), at least one; the
        attention runs over exactly these (the PyTorch net masks the others out).
        """
        out = np.empty((len(rows), self.arms), np.float32)
        _forward(tokens, np.ascontiguousarray(rows, dtype=np.int64), glob, self.emb_w, self.emb_b, self.glob_w,
                 self.glob_b, self.ln1, self.qkv_w, self.qkv_b, self.o_w, self.o_b, self.ln2, self.ff1_w, self.ff1_b,
                 self.ff2_w, self.ff2_b, self.lnf, self.eps, self.heads, self.p0, self.pf, self.hx_w, self.hp_w,
                 self.ha_w, self.h_b, self.out_w, self.out_b, out)
        return out
