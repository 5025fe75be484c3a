"""Steps per second of the Markov game env under a random masked policy (issue 3, target >= 20,000/s).

    python benchmarks/bench_env.py [--seconds 3]

One process, one thread, ``MultiArmHarvestEnv`` used directly (no gymnasium.make wrappers,
which add the passive checker), resets included in the count. The policy draws uniformly
from ``action_masks()``; its cost (about 2 us a step) is included. For each setting it also
prints the bare simulator's rate with the same policy (decide + available_mask only), so the
ratio shows what the env adds on top of the simulator. Each rate is measured ``--repeats``
times (settings interleaved) and the best and the median are printed: on a shared machine
the best is the closest to the rate of an unloaded core. Rates per CPU second of this
process (``time.process_time``) are printed too: they do not count time the process
waited for a core, so they are the one-core rate even when other jobs share the machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from harvestplan.game import MultiArmHarvestEnv  # noqa: E402
from harvestplan.sim.simulator import Simulator  # noqa: E402


def env_rate(num_fruits: int, extra: bool, seconds: float) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second of this process) of the env, random masked policy."""
    env = MultiArmHarvestEnv(num_fruits=num_fruits, n_max=50, extra_features=extra)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps = 0
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        for _ in range(200):
            valid = np.flatnonzero(env.action_masks())
            _, _, term, trunc, _ = env.step(valid[rng.integers(len(valid))])
            steps += 1
            if term or trunc:
                env.reset()
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0)


def sim_rate(num_fruits: int, seconds: float) -> tuple[float, float]:
    """(steps per wall second, per CPU second) of the bare simulator with the same policy."""
    env = MultiArmHarvestEnv(num_fruits=num_fruits, n_max=50)
    rng = np.random.default_rng(0)
    steps = 0
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        env.reset()
        sim = Simulator(env.robot, env.scene, record_trace=False)
        while not sim.done:
            m = sim.available_mask()
            valid = np.flatnonzero(m)
            f, a = divmod(int(valid[rng.integers(len(valid))]), m.shape[1])
            sim.decide(f, a)
            steps += 1
    return steps / (time.perf_counter() - t0), steps / (time.process_time() - c0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="measuring time per setting and repeat")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats per setting")
    args = parser.parse_args()
    env_rate(25, True, 0.3)  # warm up numba caches
    settings = [(n, extra) for n in (25, 50) for extra in (False, True)]
    env_rates: dict[tuple[int, bool], list[tuple[float, float]]] = {s: [] for s in settings}
    sim_rates: dict[int, list[tuple[float, float]]] = {25: [], 50: []}
    for _ in range(args.repeats):
        for n in sim_rates:
            sim_rates[n].append(sim_rate(n, args.seconds))
        for key in settings:
            env_rates[key].append(env_rate(*key, args.seconds))
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"{args.repeats} x {args.seconds:g} s per setting, load average {os.getloadavg()[0]:.2f}")
    print("| fruits | features | env steps/s, wall (best / median) | env steps per CPU-s (best) "
          "| simulator steps per CPU-s (best) | env / simulator |")
    print("|---:|---|---:|---:|---:|---:|")
    for n, extra in settings:
        wall = [w for w, _ in env_rates[(n, extra)]]
        cpu = max(c for _, c in env_rates[(n, extra)])
        base = max(c for _, c in sim_rates[n])
        print(f"| {n} | {'extra' if extra else 'faithful'} | {max(wall):,.0f} / {statistics.median(wall):,.0f} "
              f"| {cpu:,.0f} | {base:,.0f} | {cpu / base:.2f} |")


if __name__ == "__main__":
    main()
