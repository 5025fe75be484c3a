"""Refit variants of expert iteration scored on held-out labelled states (issue 11, session 7).

    python benchmarks/bench_refit_variants.py RUN '{"label-kl1": {"epochs": 10, "kl_coef": 1.0}, ...}' [SCORE_RUN]

``RUN`` is an expert-iteration run folder (its ``expert/r*/part*.npz`` chunks, saved with their
candidates and rollout makespans, and ``checkpoints/expert_r00``, the weights the labels were
recorded with). Each variant (``[expert]`` settings, plus ``relabel_tie``: relabel with that
tie in seconds first) refits those starting weights on 75 % of the states and is scored on the
other 25 % (``holdout_share``, seeded) at its epoch of lowest held-out loss: accuracy (argmax =
the shortest candidate) and regret (seconds of rollout makespan of the argmax's candidate over the
shortest; its standard error over the held-out states in brackets). ``SCORE_RUN``: score (and
fit soft targets) with that run's makespans instead, a run recorded on the same states and
candidates (for example by another ``completion``); refused otherwise. Deterministic; CPU time printed.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from harvestplan.learning.expert import load_chunks  # noqa: E402
from harvestplan.learning.expert_config import ExpertConfig  # noqa: E402
from harvestplan.learning.expert_fit import fit  # noqa: E402
from harvestplan.learning.policy_files import module_from_file  # noqa: E402
from harvestplan.learning.policy_io import load_policy_file  # noqa: E402

HOLDOUT = 0.25


def relabel(data: dict[str, np.ndarray], tie_s: float) -> dict[str, np.ndarray]:
    """The labels again under another tie: the shortest candidate if it beats the student's own by ``tie_s``."""
    v = np.where(data["cands"] >= 0, data["vals"], np.inf)
    rows = np.arange(len(v))
    b = v.argmin(axis=1)
    better = v[rows, b] < v[:, 0] - tie_s
    return {**data, "labels": np.where(better, data["cands"][rows, b], data["cands"][:, 0])}


def main() -> None:
    """Print one line per variant (the ``start`` line: the weights as recorded, no refit)."""
    th.set_num_threads(1)
    run, variants = Path(sys.argv[1]), json.loads(sys.argv[2])
    data = load_chunks(sorted((run / "expert").glob("r*/part*.npz")))
    if len(sys.argv) > 3:
        other = load_chunks(sorted((Path(sys.argv[3]) / "expert").glob("r*/part*.npz")))
        if not (np.array_equal(other["obs"], data["obs"]) and np.array_equal(other["cands"], data["cands"])):
            sys.exit(f"error: {sys.argv[3]} was not recorded on the states and candidates of {run}")
        data = {**data, "vals": other["vals"]}
    pf = load_policy_file(run / "checkpoints" / "expert_r00")
    print(f"{len(data['labels'])} labelled states, {HOLDOUT:.0%} held out", flush=True)
    for name, kw in {"start": {"epochs": 1, "learning_rate": 1e-12}, **variants}.items():
        kw = dict(kw)
        tie = kw.pop("relabel_tie", None)
        d = data if tie is None else relabel(data, float(tie))
        ecfg = ExpertConfig(**{"holdout_share": HOLDOUT, **kw})
        ref = module_from_file(pf, "reference") if ecfg.kl_coef > 0 else None
        c0 = time.process_time()
        st = fit(module_from_file(pf, name), d, ecfg, seed=2, reference=ref)
        print(f"{name:24s} epoch {st['epoch']:2d}  held-out accuracy {st['holdout_accuracy']:.3f}  "
              f"regret {st['holdout_regret_s']:.3f} s ({st['holdout_regret_se_s']:.3f})  training accuracy {st['accuracy']:.3f}  "
              f"({time.process_time() - c0:.0f} CPU-s)", flush=True)


if __name__ == "__main__":
    main()
