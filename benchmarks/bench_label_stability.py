"""How much averaging several completions per candidate steadies a rollout label (issue 11, session 7).

    python benchmarks/bench_label_stability.py [--episodes 48] [--seed 77] [--samples 4] [--temp 1.0]

The states and candidates are those of ``bench_label_noise.py`` (same seed, same states: the
student drives scenes of the training families, 20-60 fruits, the paper's robot; at about 8 states
an episode its top 3 and greedy's choice). Each candidate is completed by the student's greedy
decoding (``d``), the greedy rule (``g``) and ``2 * samples`` student completions sampled at
``temp`` (:func:`harvestplan.learning.expert.completion_matrix`, a separate seeded stream). The
completions are split into two disjoint halves and each half's mean labels the state (the rule
of ``[expert]``, ``tie_s = 0.25``); printed per split: how often the halves give the same label,
the correlation of the candidates' makespan differences to the student's own choice between the
halves, and the Spearman-Brown estimate ``2r / (1 + r)`` of the full mean's reliability. Split
``d | g`` is the single-completion label of session 7; ``d+m | g+m`` averages m samples into each
(the ``completion = "mean"`` option with ``samples = 2m`` uses both halves). CPU time per label
of the default (``student``) value and of one ``mean`` value with ``samples`` samples are timed
on the same states.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from bench_label_noise import labelled_states, runner_for, training_scenes  # noqa: E402

from harvestplan.learning.expert import completion_matrix, completion_values  # noqa: E402
from harvestplan.learning.policy_planner import PolicyRunner  # noqa: E402

TIE_S = 0.25


def _label(vals: np.ndarray) -> int:
    return int(np.argmin(vals)) if vals.min() < vals[0] - TIE_S else 0


def splits(mat: np.ndarray, k: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Two disjoint halves' mean values per split name (columns: d, g, 2k samples)."""
    s1, s2 = mat[:, 2:2 + k], mat[:, 2 + k:]
    out = {"d | g": (mat[:, 0], mat[:, 1])}
    for m in sorted({1, k // 2, k} - {0}):
        out[f"d+{m} | g+{m}"] = (np.column_stack([mat[:, :1], s1[:, :m]]).mean(1),
                                 np.column_stack([mat[:, 1:2], s2[:, :m]]).mean(1))
        out[f"{m} | {m} samples"] = (s1[:, :m].mean(1), s2[:, :m].mean(1))
    return out


def episode(runner: PolicyRunner, scene, rng, srng, a, rec: list) -> None:  # noqa: ANN001
    """At bench_label_noise's labelled states of one episode record the completion matrix and CPU times."""
    for sim, pub, _, cands in labelled_states(runner, scene, rng):
        mat = completion_matrix(runner, sim, pub, cands, 2 * a.samples, a.temp, srng)
        c0 = time.process_time()
        completion_values(runner, sim, pub, cands, "student")
        c1 = time.process_time()
        completion_values(runner, sim, pub, cands, "mean", a.samples, a.temp, srng)
        rec.append((mat, c1 - c0, time.process_time() - c1))


def main() -> None:
    """Print the stability figures of the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=48)
    ap.add_argument("--seed", type=int, default=77)
    ap.add_argument("--samples", type=int, default=4, help="sampled completions per half (2x in all)")
    ap.add_argument("--temp", type=float, default=1.0)
    ap.add_argument("--policy", default=None, help="policy file (default: the shipped policy)")
    a = ap.parse_args()
    runner = runner_for(a.policy)
    rng, srng = np.random.default_rng(a.seed), np.random.default_rng([a.seed, 1])
    rec: list = []
    c0 = time.process_time()
    for scene in training_scenes(runner, rng, a.episodes):
        episode(runner, scene, rng, srng, a, rec)
    print(f"labelled states {len(rec)}, samples per half {a.samples}, temperature {a.temp}; "
          f"{time.process_time() - c0:.1f} CPU-s in all")
    per = {name: [] for name in splits(rec[0][0], a.samples)}
    for mat, _, _ in rec:
        for name, (va, vb) in splits(mat, a.samples).items():
            per[name].append((_label(va) == _label(vb), list(va[1:] - va[0]), list(vb[1:] - vb[0])))
    for name, rows in per.items():
        da = np.concatenate([r[1] for r in rows])
        db = np.concatenate([r[2] for r in rows])
        r = float(np.corrcoef(da, db)[0, 1])
        print(f"{name:>16}: same label {np.mean([x[0] for x in rows]):.3f}; correlation {r:.3f}; "
              f"full-mean reliability {2 * r / (1 + r):.3f}")
    allv = np.concatenate([m[:, 2:] for m, _, _ in rec])
    print(f"mean makespan of a candidate: student {np.mean(np.concatenate([m[:, 0] for m, _, _ in rec])):.2f} s, "
          f"greedy rule {np.mean(np.concatenate([m[:, 1] for m, _, _ in rec])):.2f} s, sampled {allv.mean():.2f} s")
    print(f"CPU-s per label: student (the default) {np.mean([x[1] for x in rec]):.4f}; "
          f"mean of d, g and {a.samples} samples {np.mean([x[2] for x in rec]):.4f}")


if __name__ == "__main__":
    main()
