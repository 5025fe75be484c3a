"""The learned policy against the baselines on held-out seeded scenes (issue 5).

    python benchmarks/bench_policy.py [--scenes 20] [--k 8] [--policy STEM] [--write-docs]

For 25 and 50 fruits, static and dynamic (the paper's retries, ``with_retries`` p = 0.2 on
the same layouts): ``ppo`` (greedy decoding), ``ppo-best-of-k``, ``tao-ga``, ``greedy`` and
the best-known search ``best``, each on the same ``--scenes`` uniform scenes from seeds
2,000,000 + i (training draws from ``default_rng([seed, ...])`` streams and evaluates on
seeds 900,000 + i, so these layouts are unseen). Records mean makespan, mean remaining
fruits and mean calculation time; gaps of ``ppo`` to tao-ga and to best; the greedy-plan
latency of ``ppo`` for 50 fruits on one thread; and PPO training throughput (env steps/s)
of both networks. ``--write-docs`` replaces the ``## PPO policy`` section of
docs/benchmarks.md up to its first ``###`` subsection (the rest is kept). ``--baselines-json`` caches the baseline
rows (they do not depend on the policy).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from benchlib import measured_header, policy_meta, write_section  # noqa: E402

from harvestplan.experiments.report import policy_recipe  # noqa: E402
from harvestplan.learning.curriculum import held_out_scenes  # noqa: E402
from harvestplan.planners.registry import get_planner  # noqa: E402
from harvestplan.robot.io import paper_robot  # noqa: E402

FIRST_SEED = 2_000_000
BASELINES = ("tao-ga", "greedy", "best")
SECTION = "## PPO policy"


def run_planner(name: str, options: dict, scenes: list) -> dict[str, float]:
    """Mean makespan, remaining fruits and calculation time of one planner over scenes."""
    robot = paper_robot()
    spans, rem, calc = [], [], []
    planner = get_planner(name, **options)
    for i, sc in enumerate(scenes):
        res = planner.solve(robot, sc, seed=i).result
        spans.append(res.makespan_s)
        rem.append(res.remaining)
        calc.append(res.planning_time_s)
    return {"makespan_s": float(np.mean(spans)), "remaining": float(np.mean(rem)), "calc_s": float(np.mean(calc)),
            "calc_max_s": float(np.max(calc))}


def quality(planners: dict[str, dict], num_scenes: int, cache: dict | None) -> dict[str, dict[str, dict]]:
    """``rows[setting][planner]`` for settings ``static-25``, ``static-50``, ``dynamic-25``, ``dynamic-50``."""
    robot = paper_robot()
    rows: dict[str, dict[str, dict]] = {}
    for dyn in (False, True):
        for n in (25, 50):
            key = f"{'dynamic' if dyn else 'static'}-{n}"
            scenes = held_out_scenes(robot, n, num_scenes, first_seed=FIRST_SEED, dynamic=dyn)
            rows[key] = {}
            for name, opts in planners.items():
                if cache is not None and name in cache.get(key, {}):
                    rows[key][name] = cache[key][name]
                    continue
                rows[key][name] = run_planner(name, opts, scenes)
                print(key, name, rows[key][name], flush=True)
    return rows


def latency_50(policy: str | None, num_scenes: int) -> dict[str, float]:
    """Greedy-plan calculation time of ``ppo`` for 50 fruits (one thread), after a warm-up.

    Wall time is the planner's ``planning_time_s``; CPU time (``time.process_time`` around
    the whole run, simulator included) does not count waiting for a shared core, so it is
    an upper bound on the one-core planning time.
    """
    robot = paper_robot()
    scenes = held_out_scenes(robot, 50, num_scenes, first_seed=FIRST_SEED)
    p = get_planner("ppo", **({"policy": policy} if policy else {}))
    p.solve(robot, scenes[0])
    ts, cpu = [], []
    for sc in scenes:
        c0 = time.process_time()
        ts.append(p.solve(robot, sc, seed=0).result.planning_time_s)
        cpu.append(time.process_time() - c0)
    return {"median_ms": 1e3 * statistics.median(ts), "min_ms": 1e3 * min(ts), "max_ms": 1e3 * max(ts),
            "cpu_median_ms": 1e3 * statistics.median(cpu)}


def throughput(seconds_steps: int = 2048) -> dict[str, float]:
    """PPO env steps per second (rollout + update, cpu-preset settings, one thread) for both networks."""
    import torch

    from harvestplan.learning.config import preset
    from harvestplan.learning.train import make_model

    torch.set_num_threads(1)
    out = {}
    for network in ("fruit_attention", "paper"):
        cfg = preset("cpu", network=network)
        model = make_model(cfg, paper_robot(), len(cfg.stages) - 1, 0, None)
        model.learn(cfg.ppo.n_envs * cfg.ppo.n_steps)  # warm-up (numba, allocator)
        t0 = time.perf_counter()
        model.learn(seconds_steps, reset_num_timesteps=False)
        out[network] = seconds_steps / (time.perf_counter() - t0)
    return out


def gap(a: float, b: float) -> str:
    """Relative difference of ``a`` to ``b`` in percent."""
    return f"{100.0 * (a - b) / b:+.1f} %"


def markdown(rows: dict, lat: dict, thr: dict, args: argparse.Namespace, meta: dict) -> str:
    """The ``## PPO policy`` section."""
    names = list(next(iter(rows.values())))
    lines = [SECTION, "", *measured_header(),
             f"Policy: `{meta.get('policy')}` ({meta.get('network')}: {policy_recipe(meta)}; "
             "docs/learning.md). Held-out uniform scenes, seeds 2,000,000 + i; dynamic = the same layouts with "
             "`with_retries(p=0.2)`. Means over the scenes; calc = planning time per scene.", ""]
    for key, res in rows.items():
        lines += [f"**{key}** ({args.scenes} scenes)", "", "| planner | makespan (s) | remaining | calc (s) | vs tao-ga | vs best |",
                  "|---|---|---|---|---|---|"]
        for n in names:
            r = res[n]
            lines.append(f"| {n} | {r['makespan_s']:.1f} | {r['remaining']:.2f} | {r['calc_s']:.3f} | "
                         f"{gap(r['makespan_s'], res['tao-ga']['makespan_s'])} | {gap(r['makespan_s'], res['best']['makespan_s'])} |")
        lines.append("")
    lines += [f"Greedy plan for 50 fruits (`ppo`, one thread): median {lat['median_ms']:.1f} ms "
              f"(min {lat['min_ms']:.1f}, max {lat['max_ms']:.1f}) wall over {args.scenes} scenes; CPU time of the whole run "
              f"(simulator included) median {lat['cpu_median_ms']:.1f} ms; target <= 50 ms.", "",
              "Training throughput (MaskablePPO rollout + update, cpu-preset settings, one thread): " +
              ", ".join(f"{k} {v:.0f} env steps/s" for k, v in thr.items()) + ".", ""]
    return "\n".join(lines)


def main() -> None:
    """Command-line entry."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--k", type=int, default=8)
    ap.add_argument("--policy", default=None, help="policy stem (default: the shipped policy)")
    ap.add_argument("--baselines-json", default=None, help="read/write cached baseline rows here")
    ap.add_argument("--only-baselines", action="store_true")
    ap.add_argument("--baselines", default=",".join(BASELINES), help="comma-separated baseline planners")
    ap.add_argument("--extra-policy", action="append", default=[], metavar="LABEL=STEM",
                    help="also run greedy decoding of another policy file (e.g. the paper network)")
    ap.add_argument("--write-docs", action="store_true")
    ap.add_argument("--json", default=None, help="write all results as JSON")
    a = ap.parse_args()
    pol = {"policy": a.policy} if a.policy else {}
    cache = None
    if a.baselines_json and Path(a.baselines_json).exists():
        cache = json.loads(Path(a.baselines_json).read_text())
    base = quality({n: {} for n in a.baselines.split(",")}, a.scenes, cache)
    if a.baselines_json:
        merged = cache or {}
        for k, v in base.items():
            merged.setdefault(k, {}).update(v)
        Path(a.baselines_json).write_text(json.dumps(merged, indent=1))
        base = {k: {n: merged[k][n] for n in BASELINES if n in merged[k]} for k in merged}
    if a.only_baselines:
        return
    ours = quality({"ppo": pol, "ppo-best-of-k": {**pol, "k": a.k}}, a.scenes, None)
    rows = {k: {"ppo": ours[k]["ppo"], f"ppo-best-of-{a.k}": ours[k]["ppo-best-of-k"]} for k in base}
    for spec in a.extra_policy:
        label, stem = spec.split("=", 1)
        extra = quality({"ppo": {"policy": stem}}, a.scenes, None)
        for k in rows:
            rows[k][label] = extra[k]["ppo"]
    for k in rows:
        rows[k].update(base[k])
    lat = latency_50(a.policy, a.scenes)
    thr = throughput()
    stem, m = policy_meta(a.policy)
    meta = {**m, "policy": str(stem.name)}
    text = markdown(rows, lat, thr, a, meta)
    print(text)
    if a.json:
        short = {k: meta.get(k) for k in ("policy", "network", "step", "weights_sha256")}
        Path(a.json).write_text(json.dumps({"rows": rows, "latency": lat, "throughput": thr, "meta": short}, indent=1))
    if a.write_docs:
        write_section(SECTION, text, keep_subsections=True)


if __name__ == "__main__":
    main()
