"""The compiled per-fruit forward against a reference version of it: the same logits bit for bit, and how fast.

Run:  git show efc675b:src/harvestplan/learning/fast_net.py > /tmp/fast_net_ref.py
      python benchmarks/profile_forward.py --reference /tmp/fast_net_ref.py

Plays ``ppo`` (the shipped policy) on seeded scenes (uniform and clumps; 5, 25, 50, 100 and 200
fruits; three seeds each) and records every state the network scores (tokens, rows, global
vector). Then scores each state with this tree's :class:`~harvestplan.learning.fast_net.CompiledFruitNet`
and with the reference file's (a ``fast_net.py`` of another commit, loaded as a module of its
own) and prints how many states' logits differ in any bit, and the mean time per state of
each, by the number of tokens the network sees. A profile, not a benchmark of record.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path
from typing import Any

import numpy as np

from harvestplan.learning import fast_net
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene

State = tuple[np.ndarray, np.ndarray, np.ndarray]


def load_reference(path: Path) -> Any:  # noqa: ANN401 - a module
    """The reference ``fast_net.py`` as a module of its own (its kernels compile apart from this tree's)."""
    spec = importlib.util.spec_from_file_location("fast_net_reference", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot load {path} as a Python module; give a fast_net.py file")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def recorded_states(robot: Any) -> list[State]:  # noqa: ANN401
    """Every state ``ppo`` scores on the seeded scenes (copies of what the network is given)."""
    states: list[State] = []
    scored = fast_net.CompiledFruitNet.logits

    def record(self: fast_net.CompiledFruitNet, tok: np.ndarray, rows: np.ndarray, glob: np.ndarray) -> np.ndarray:
        states.append((tok.copy(), np.array(rows), glob.copy()))
        return scored(self, tok, rows, glob)

    fast_net.CompiledFruitNet.logits = record  # type: ignore[method-assign]
    try:
        for family in ("uniform", "clumps"):
            for n in (5, 25, 50, 100, 200):
                for seed in range(3):
                    get_planner("ppo").solve(robot, make_scene(robot, n, np.random.default_rng([seed, n]), family),
                                             seed=seed)
    finally:
        fast_net.CompiledFruitNet.logits = scored  # type: ignore[method-assign]
    return states


def mean_us(net: Any, states: list[State]) -> float:  # noqa: ANN401
    """Mean wall time of one ``logits`` call over ``states`` (microseconds), after one warm pass."""
    for s in states[:5]:
        net.logits(*s)
    t0 = time.perf_counter()
    for s in states:
        net.logits(*s)
    return (time.perf_counter() - t0) / len(states) * 1e6


def main() -> None:
    """Record the states, compare the two forwards, print a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, required=True, help="a fast_net.py of another commit")
    args = ap.parse_args()
    ref_module = load_reference(args.reference)
    robot = paper_robot()
    states = recorded_states(robot)
    net = get_planner("ppo")._runner_for(robot).policy.fruit_net
    here, ref = fast_net.CompiledFruitNet(net), ref_module.CompiledFruitNet(net)
    differ = sum(not np.array_equal(here.logits(*s).view(np.int32), ref.logits(*s).view(np.int32)) for s in states)
    print(f"{len(states)} states; logits differing in any bit: {differ}\n")
    print("| tokens | states | reference (us) | this tree (us) |\n|---|---|---|---|")
    for lo, hi in ((1, 10), (11, 30), (31, 45), (46, 50)):
        sel = [s for s in states if lo <= len(s[1]) <= hi]
        if sel:
            print(f"| {lo}-{hi} | {len(sel)} | {mean_us(ref, sel):.1f} | {mean_us(here, sel):.1f} |")


if __name__ == "__main__":
    main()
