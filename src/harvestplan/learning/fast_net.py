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
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from harvestplan.util.jit import compiled, njit

if TYPE_CHECKING:
    from harvestplan.learning.extractors import FruitAttentionNet


@njit(cache=True)
def _linear(x: np.ndarray, w_t: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out [k, J] = x [k, K] @ w_t [K, J] + b [J]``.

    Four rows at a time share each load of a weight row; the inner loop runs along J
    (vectorised).
    """
    k, kk = x.shape
    jj = w_t.shape[1]
    for i in range(k):
        for j in range(jj):
            out[i, j] = b[j]
    i0 = 0
    while i0 + 4 <= k:
        o0, o1, o2, o3 = out[i0], out[i0 + 1], out[i0 + 2], out[i0 + 3]
        for c in range(kk):
            x0, x1, x2, x3 = x[i0, c], x[i0 + 1, c], x[i0 + 2, c], x[i0 + 3, c]
            wr = w_t[c]
            for j in range(jj):
                w = wr[j]
                o0[j] += x0 * w
                o1[j] += x1 * w
                o2[j] += x2 * w
                o3[j] += x3 * w
        i0 += 4
    for i in range(i0, k):
        oi = out[i]
        for c in range(kk):
            xc, wr = x[i, c], w_t[c]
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

    Per head: scores ``S = (Q / sqrt(d_h)) K^T`` by :func:`_linear`, a softmax per row, then
    each output as dot products of the row with ``V``'s columns.
    """
    k = qkv.shape[0]
    d = out.shape[1]
    dh = d // heads
    scale = np.float32(1.0 / math.sqrt(dh))
    q = np.empty((k, dh), np.float32)
    kt = np.empty((dh, k), np.float32)
    vt = np.empty((dh, k), np.float32)
    zero = np.zeros(k, np.float32)
    s = np.empty((k, k), np.float32)
    for h in range(heads):
        q0, k0, v0 = h * dh, d + h * dh, 2 * d + h * dh
        for j in range(k):
            for c in range(dh):
                q[j, c] = qkv[j, q0 + c] * scale
                kt[c, j] = qkv[j, k0 + c]
                vt[c, j] = qkv[j, v0 + c]
        _linear(q, kt, zero, s)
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
            inv = np.float32(1.0) / tot
            for c in range(dh):
                vc = vt[c]
                acc = np.float32(0.0)
                for j in range(k):
                    acc += si[j] * vc[j]
                out[i, q0 + c] = acc * inv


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
    _linear(h, hx_w, h_b, base)
    for i in range(k):
        for a in range(ha_w.shape[0]):
            acc = np.float32(out_b)
            for j in range(dh):
                z = base[i, j] + ha_w[a, j]
                for c in range(pf):
                    z += t32[i, p0 + a * pf + c] * hp_w[c, j]
                if z > 0.0:
                    acc += z * out_w[j]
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
        def f32(t):  # noqa: ANN001, ANN202
            return np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32)

        blocks = list(net.blocks)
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
