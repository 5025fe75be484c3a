"""Two policy files side by side on the held-out benchmark's scenes: the ship gate of issue 11.

    python benchmarks/bench_heldout_policies.py --policy shipped --policy runs/x/checkpoints/best --cache q.json
    python benchmarks/bench_heldout_policies.py ... --write-docs      # replaces its section of docs/benchmarks.md

The scenes are those of ``bench_quality.py`` (held-out families overlap, one-side, bottom-heavy,
dense; seeds 3,000,000 + i), which neither policy trained on (refused otherwise). Rows: static
25 / 50 / 100 / 200 fruits and dynamic 25 / 50 (retries p = 0.2) on the paper's robot, apple12 at
50 / 100 and random robots of 2-6 beams x 1-2 arms at 50 fruits. Columns: ``ppo`` (one greedy
rollout) of each policy and ``greedy``, their ratio, fruits left, and each policy's CPU time
per plan (``time.process_time`` of the whole run, simulator included, one thread); a last line
gives each policy's mean of the rows' ratios (the gate's figure). Everything
here is deterministic (no wall-clock budget), so the makespans repeat on any machine under any
load; only the CPU times depend on the machine. Results are cached per (row, scene, planner).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from bench_quality import HELD_OUT, scenes_for, trained_families  # noqa: E402
from benchlib import measured_header, policy_meta, write_section  # noqa: E402

from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.robot.generators import random_robot  # noqa: E402
from harvestplan.robot.io import load_robot  # noqa: E402
from harvestplan.scene.generators import make_scene  # noqa: E402

SECTION = "## Held-out policy comparison (issue 11, session 5)"


def tasks(scenes: int, random_robots: int) -> list[tuple[str, object, int, bool]]:
    """``(row, robot, fruits, dynamic)`` of every row."""
    paper = load_robot("paper")
    rows = [(f"static-{n}", paper, n, False) for n in (25, 50, 100, 200)]
    rows += [(f"dynamic-{n}", paper, n, True) for n in (25, 50)]
    rows += [(f"apple12-{n}", load_robot("apple12"), n, False) for n in (50, 100)]
    rows += [(f"random #{s} ({r.name})-50", r, 50, False)
             for s in range(random_robots) for r in [random_robot(np.random.default_rng(s), max_arms=2)]]
    return rows


class Cache:
    """Planner results per key in a JSON file (resumable)."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.data = json.loads(path.read_text()) if path and path.exists() else {}
        self.warm: set[str] = set()

    def run(self, key: str, robot, scene, name: str, opts: dict) -> dict:  # noqa: ANN001
        if key in self.data:
            return self.data[key]
        p = get_planner(name, **opts)
        tag = f"{name}{sorted(opts.items())}"
        if tag not in self.warm:  # the first run loads and compiles (not planning time)
            p.solve(robot, make_scene(robot, 10, np.random.default_rng(0)), seed=0)
            self.warm.add(tag)
        c0 = time.process_time()
        res = p.solve(robot, scene, seed=0).result
        self.data[key] = {"makespan_s": res.makespan_s, "remaining": res.remaining, "cpu_s": time.process_time() - c0}
        if self.path:
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.data, indent=0))
            tmp.replace(self.path)
        print(key, {k: round(v, 3) for k, v in self.data[key].items()}, flush=True)
        return self.data[key]


def measure(cache: Cache, policies: list[tuple[str, str | None, str]], args: argparse.Namespace) -> dict:
    """``out[row][column]`` = per-scene result dicts; columns are the policy labels and ``greedy``.

    A policy's results are cached under its weights' checksum, not its label: a label that names
    another file later (``shipped`` after a new policy ships) cannot return the old file's results.
    """
    out: dict = {}
    for row, robot, n, dyn in tasks(args.scenes, args.random_robots):
        cols: dict[str, list] = {}
        for fam in HELD_OUT:
            for i, sc in enumerate(scenes_for(robot, fam, n, args.scenes, dyn)):
                base = f"{row}/{fam}/{i}"
                cols.setdefault("greedy", []).append(cache.run(f"{base}/greedy", robot, sc, "greedy", {}))
                for label, stem, sha in policies:
                    opts = {"policy": stem} if stem else {}
                    cols.setdefault(label, []).append(cache.run(f"{base}/ppo@{sha}", robot, sc, "ppo", opts))
        out[row] = cols
    return out


def _m(xs: list[dict], k: str = "makespan_s") -> float:
    return float(np.mean([x[k] for x in xs]))


def markdown(out: dict, policies: list[tuple[str, str | None, str]], args: argparse.Namespace) -> str:
    """The docs section: one line per row, ppo / greedy of each policy and their CPU per plan."""
    labels = [lab for lab, _, _ in policies]
    lines = [SECTION, "", *measured_header("shared with other jobs: the makespans are deterministic, the CPU times "
                                           "are per plan on one thread"),
             f"Held-out families {', '.join(HELD_OUT)}, {args.scenes} scene(s) each per row (seeds 3,000,000 + i, "
             "the scenes of bench_quality.py). Means over scenes; ratios are of the means.", "",
             "| row | greedy | " + " | ".join(f"ppo [{lab}]" for lab in labels) + " | "
             + " | ".join(f"ppo/greedy [{lab}]" for lab in labels) + " | "
             + " | ".join(f"CPU ms/plan [{lab}]" for lab in labels) + " | remaining " + " / ".join(labels) + " |",
             "|---|---|" + "---|" * (3 * len(labels) + 1)]
    for row, c in out.items():
        g = _m(c["greedy"])
        lines.append(f"| {row} | {g:.1f} | " + " | ".join(f"{_m(c[lab]):.1f}" for lab in labels) + " | "
                     + " | ".join(f"{_m(c[lab]) / g:.3f}" for lab in labels) + " | "
                     + " | ".join(f"{1e3 * _m(c[lab], 'cpu_s'):.0f}" for lab in labels) + " | "
                     + " / ".join(f"{_m(c[lab], 'remaining'):.2f}" for lab in labels) + " |")
    means = [np.mean([_m(c[lab]) / _m(c["greedy"]) for c in out.values()]) for lab in labels]
    lines.append(f"| **mean of the {len(out)} rows** (of the unrounded ratios) | |" + " |" * len(labels)
                 + "".join(f" {x:.4f} |" for x in means) + " |" * (len(labels) + 1))
    return "\n".join(lines) + "\n"


def main() -> None:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", action="append", default=[],
                    help="policy stem, or 'shipped' (repeat: one column each; default: the shipped policy)")
    ap.add_argument("--label", action="append", default=[], help="column label of each --policy")
    ap.add_argument("--scenes", type=int, default=3, help="scenes per held-out family and row")
    ap.add_argument("--random-robots", type=int, default=4)
    ap.add_argument("--cache", default=None)
    ap.add_argument("--write-docs", action="store_true")
    a = ap.parse_args()
    stems = a.policy or ["shipped"]
    labels = a.label + [Path(s).parent.parent.name or s for s in stems[len(a.label):]]
    policies = []
    for lab, s in zip(labels, stems):
        stem = None if s == "shipped" else s
        path, meta = policy_meta(stem)
        if trained_families(meta) & set(HELD_OUT):
            sys.exit(f"error: policy {path} trained on {sorted(trained_families(meta) & set(HELD_OUT))}: not held out")
        policies.append((lab, stem, str(meta.get("weights_sha256", path))[:16]))
    out = measure(Cache(Path(a.cache) if a.cache else None), policies, a)
    text = markdown(out, policies, a)
    print(text)
    if a.write_docs:
        write_section(SECTION, text)


if __name__ == "__main__":
    main()
