"""Labelled states for the value network and its regression fit (issue 11, session 12).

:func:`value_episode` lets the student drive one static episode (argmax at every decision) and
keeps two kinds of states, every target exact and from the one simulator:

* **on-policy** states (a share ``on_states / n`` of the decisions): their remaining makespan
  under the student, ``(final makespan - now) / 10 s``;
* **sibling groups** (a share ``label_states / n``): the student's top 3 and greedy's choice,
  each committed on a copy of the simulator and advanced to its next decision ``s'``; the
  successor's tokens are kept and it is completed by the student
  (:func:`harvestplan.learning.expert._student_values`: in a static scene that is exactly
  ``Q^pi(s, a)``), target ``(Q - t(s')) / 10 s``.

:func:`fit_value` regresses :class:`harvestplan.learning.value_net.ValueNet` on both (Huber) and
adds a pairwise term on the groups: the centred predicted makespans ``t(s') / 10 + V(s')`` of
siblings against their centred ``Q / 10``, which is what the lookahead's choice depends on.
Seeded: the same data, seed and epochs give the same weights.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from torch import nn

from harvestplan.learning.expert import _after, _student_values, candidate_actions
from harvestplan.learning.features import TIME_SCALE_S
from harvestplan.learning.value_lookahead import successor_tokens
from harvestplan.learning.value_net import ValueNet, pad_tokens
from harvestplan.planners.greedy import GreedyPlanner
from harvestplan.sim.simulator import Simulator

if TYPE_CHECKING:
    from harvestplan.learning.policy_planner import PolicyRunner
    from harvestplan.scene.scene import Scene


@dataclass
class ValueData:
    """Labelled states: ``tokens[i] [k_i, F]``, ``glob [N, U]``, ``target [N]`` (10 s units),
    ``group [N]`` (-1: on-policy; else the sibling group), ``now_s``, ``q_s`` (the makespan), ``rank``
    (candidate index, 0 = the student's choice; -1 on-policy) and ``size`` (the scene's fruits)."""

    tokens: list[np.ndarray] = field(default_factory=list)
    glob: list[np.ndarray] = field(default_factory=list)
    rows: list[tuple[float, int, float, float, int, int]] = field(default_factory=list)  # target, group, now, q, rank, size

    def add(self, tok: np.ndarray, glob: np.ndarray, row: tuple[float, int, float, float, int, int]) -> None:
        """Append one state."""
        self.tokens.append(tok)
        self.glob.append(glob)
        self.rows.append(row)

    def column(self, name: str) -> np.ndarray:
        """One of ``target, group, now_s, q_s, rank, size`` as an array ``[N]``."""
        j = ("target", "group", "now_s", "q_s", "rank", "size").index(name)
        return np.array([r[j] for r in self.rows], dtype=np.float64)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat arrays for ``np.savez`` (tokens concatenated, ``lens`` per state)."""
        F = max([t.shape[1] for t in self.tokens if t.ndim == 2 and len(t)] + [1])
        toks = [t.reshape(-1, F) for t in self.tokens]
        return {"tokens": np.concatenate(toks + [np.zeros((0, F), np.float32)]).astype(np.float32),
                "lens": np.array([len(t) for t in toks], np.int64), "glob": np.stack(self.glob).astype(np.float32),
                "rows": np.array(self.rows, np.float64).reshape(-1, 6)}

    @classmethod
    def from_arrays(cls, arrays: list[dict[str, np.ndarray]]) -> ValueData:
        """Concatenate saved parts (group ids renumbered so parts never share one)."""
        out, offset = cls(), 0
        for z in arrays:
            ends = np.cumsum(z["lens"])
            out.tokens += np.split(z["tokens"], ends[:-1]) if len(ends) else []
            out.glob += list(z["glob"])
            rows = z["rows"].copy()
            grp = rows[:, 1] >= 0
            rows[grp, 1] += offset
            offset = int(rows[grp, 1].max()) + 1 if grp.any() else offset
            out.rows += [tuple(r) for r in rows]  # type: ignore[misc]
        return out


def value_episode(runner: PolicyRunner, robot: Any, scene: Scene, rng: np.random.Generator, data: ValueData,
                  group0: int, label_states: int = 20, on_states: int = 40) -> int:
    """Drive one episode, adding its states to ``data`` (module docstring); returns the next free group id."""
    sim = Simulator(robot, scene, record_trace=False)
    pub, greedy, M, n = scene.public(), GreedyPlanner(), runner.M, scene.num_fruits
    p_label, p_on = min(1.0, label_states / max(n, 1)), min(1.0, on_states / max(n, 1))
    on: list[tuple[np.ndarray, np.ndarray, float]] = []
    gid = group0
    while not sim.done:
        lg = runner.logits([sim], pub.observed_m)[0]
        top = int(np.argmax(lg))
        if rng.random() < p_on:
            on.append((*successor_tokens(runner, sim, pub.observed_m), sim.now_s))
        if rng.random() < p_label:
            gf, ga = greedy.decide(sim, pub, rng)
            order = candidate_actions(lg, 3, int(gf) * M + int(ga))
            after = _after(sim, [divmod(a, M) for a in order])
            kept = [(r, *successor_tokens(runner, s, pub.observed_m), s.now_s) for r, s in enumerate(after) if not s.done]
            q = _student_values(runner, after, pub)
            for r, tok, glob, now in kept:
                data.add(tok, glob, ((q[r] - now) / TIME_SCALE_S, gid, now, float(q[r]), r, n))
            gid += 1
        sim.decide(*divmod(top, M))
    for tok, glob, now in on:
        data.add(tok, glob, ((sim.makespan_s - now) / TIME_SCALE_S, -1, now, sim.makespan_s, -1, n))
    return gid


def predict(model: ValueNet, data: ValueData, idx: np.ndarray, batch: int = 64) -> np.ndarray:
    """``V`` (10 s units) of the states ``idx``, batched by token count."""
    model.eval()
    out = np.zeros(len(idx))
    order = np.argsort([len(data.tokens[i]) for i in idx], kind="stable")
    F = model.net.F
    with th.inference_mode():
        for s in range(0, len(idx), batch):
            sel = np.asarray(idx)[order[s:s + batch]]
            tok = th.as_tensor(pad_tokens([data.tokens[i] for i in sel], F))
            out[order[s:s + batch]] = model(tok, th.as_tensor(np.stack([data.glob[i] for i in sel]))).numpy()
    return out


def lookahead_regret(data: ValueData, score: np.ndarray) -> dict[int, tuple[float, float, int, float]]:
    """Per scene size: ``(student's regret, regret of argmin score, groups, standard error of their difference)``
    in seconds over the sibling groups.

    Regret: the chosen candidate's makespan ``Q`` over the group's best; the student's choice is rank 0.
    """
    grp, rank, q, size = data.column("group"), data.column("rank"), data.column("q_s"), data.column("size")
    out = {}
    for n in np.unique(size[grp >= 0]):
        own, chosen = [], []
        for g in np.unique(grp[(grp >= 0) & (size == n)]):
            m = np.flatnonzero(grp == g)
            if len(m) < 2 or 0 not in rank[m]:
                continue
            own.append(q[m][rank[m] == 0][0] - q[m].min())
            chosen.append(q[m][int(np.argmin(score[m]))] - q[m].min())
        diff = np.subtract(chosen, own)
        out[int(n)] = (float(np.mean(own)), float(np.mean(chosen)), len(own), float(diff.std() / np.sqrt(len(diff))))
    return out


def _pair_loss(pred: th.Tensor, q: th.Tensor, sizes: list[int]) -> th.Tensor:
    """Mean over groups of the squared error of centred predictions against centred targets."""
    loss, o = pred.new_zeros(()), 0
    for k in sizes:
        a, b = pred[o:o + k], q[o:o + k]
        loss = loss + (((a - a.mean()) - (b - b.mean())) ** 2).mean()
        o += k
    return loss / max(len(sizes), 1)


def fit_value(model: ValueNet, data: ValueData, epochs: int, seed: int, pair_weight: float = 1.0,
              lr: float = 3e-4, on_batch: int = 32, group_batch: int = 12,
              log: Any = None) -> list[dict[str, float]]:
    """Train ``model`` in place (module docstring); per-epoch mean losses. ``log(epoch, stats)`` after each epoch."""
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    grp = data.column("group")
    on = np.flatnonzero(grp < 0)
    groups = [np.flatnonzero(grp == g) for g in np.unique(grp[grp >= 0])]
    groups = [g for g in groups if len(g) >= 2]
    target, now, q = data.column("target"), data.column("now_s"), data.column("q_s")
    opt = th.optim.Adam(model.parameters(), lr=lr)
    stats = []
    for ep in range(epochs):
        model.train()
        p_on, p_g = rng.permutation(on), rng.permutation(len(groups))
        steps = max(len(p_on) // on_batch, len(p_g) // group_batch, 1)
        tot = np.zeros(2)
        for b in range(steps):
            i_on = p_on[(b * on_batch) % max(len(p_on), 1):][:on_batch]
            gs = [groups[p_g[(b * group_batch + j) % len(p_g)]] for j in range(group_batch)] if groups else []
            i_g = np.concatenate(gs) if gs else np.zeros(0, np.int64)
            idx = np.concatenate([i_on, i_g]).astype(np.int64)
            tok = th.as_tensor(pad_tokens([data.tokens[i] for i in idx], model.net.F))
            pred = model(tok, th.as_tensor(np.stack([data.glob[i] for i in idx])))
            l_reg = nn.functional.smooth_l1_loss(pred, th.as_tensor(target[idx], dtype=th.float32), beta=1.0)
            pg = pred[len(i_on):] + th.as_tensor(now[i_g] / TIME_SCALE_S, dtype=th.float32)
            l_pair = _pair_loss(pg, th.as_tensor(q[i_g] / TIME_SCALE_S, dtype=th.float32), [len(g) for g in gs])
            loss = l_reg + pair_weight * l_pair
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            tot += [float(l_reg.detach()), float(l_pair.detach())]
        stats.append({"epoch": ep, "huber": tot[0] / steps, "pair": tot[1] / steps})
        if log is not None:
            log(ep, stats[-1])
    return stats
