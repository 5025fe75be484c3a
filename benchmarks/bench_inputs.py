"""Hostile inputs refused in bounded time, and what linear replay of plan waypoints keeps.

Run:  python benchmarks/bench_inputs.py

(a) seconds to refuse oversized or pathological inputs (long dotted TOML keys, deep JSON,
    a scene above the fruit limit), beside tomllib's own cost on dotted keys, which grows with
    the square of the key's length;
(b) for tao-ga plans on clustered scenes: the smallest d_x and d_z gaps of linear replay of the
    format-2 waypoints versus format-1-style waypoints (each arm's move starts and ends only),
    the file size and the waypoints per arm.
Prints markdown tables (figures and ratios, no assertions).
"""

from __future__ import annotations

import json
import platform
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np

from harvestplan.errors import HarvestPlanError
from harvestplan.export.plan_file import plan_to_dict
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import load_robot
from harvestplan.scene.generators import make_scene
from harvestplan.scene.io import load_scene


def _refuse_s(fn) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    try:
        fn()
    except HarvestPlanError:
        pass
    return time.perf_counter() - t0


def refusal_table() -> list[str]:
    """Markdown rows: seconds to refuse each hostile input, and tomllib's dotted-key cost."""
    rows = ["| input | size | seconds |", "|---|---|---|"]
    for parts in (1000, 2000, 4000):
        text = "a" + ".a" * parts + " = 1\n"
        t0 = time.perf_counter()
        tomllib.loads(text)
        rows.append(f"| tomllib alone, dotted key of {parts} parts | {len(text) // 1024} KB | {time.perf_counter() - t0:.3f} |")
    with tempfile.TemporaryDirectory() as d:
        cases = {
            "robot.toml": ("a" + ".a" * 100_000 + " = 1\n", load_robot, "robot TOML, dotted key of 100,000 parts"),
            "deep.json": ("[" * 1_000_000 + "]" * 1_000_000, load_scene, "scene JSON nested 1,000,000 deep"),
            "big.csv": ("x_m,y_m,z_m\n" + "0.5,0.1,1.0\n" * 20_001, load_scene, "scene CSV of 20,001 fruits"),
        }
        for name, (text, reader, label) in cases.items():
            p = Path(d) / name
            p.write_text(text, encoding="utf-8")
            rows.append(f"| {label} (refused) | {len(text) // 1024} KB | {_refuse_s(lambda: reader(p)):.3f} |")
    return rows


def _min_gaps(content: dict, thin: bool) -> tuple[float, float, int]:
    arms, motion = content["arms"], content["motion"]
    wps = []
    for arm in arms:
        wp = arm["waypoints"]
        t = np.asarray(wp["t_s"])
        if thin:  # format 1: each arm's own move starts and ends
            keep = {0.0, *(m["start_s"] for m in arm["moves"]), *(m["start_s"] + m["duration_s"] for m in arm["moves"])}
            idx = np.unique(np.clip(np.searchsorted(t, np.round(sorted(keep), 9)), 0, len(t) - 1))
        else:
            idx = np.arange(len(t))
        wps.append((t[idx], *(np.asarray(wp[k])[idx] for k in ("x_m", "y_m", "z_m"))))
    grid = np.unique(np.concatenate([w[0] for w in wps]))
    grid = np.unique(np.concatenate([grid, 0.5 * (grid[1:] + grid[:-1])]))
    pos = [np.stack([np.interp(grid, w[0], w[k]) for k in (1, 2, 3)], 1) for w in wps]
    groups = [g["arm_ids"] for g in motion["groups"]]
    dx = min(float(np.min(pos[b][:, 0] - pos[a][:, 0])) for ids in groups for a, b in zip(ids, ids[1:]))
    dz = min(float(np.min(np.minimum(pos[u[0]][:, 2], pos[u[-1]][:, 2]) - np.maximum(pos[w[0]][:, 2], pos[w[-1]][:, 2])))
             for u, w in zip(groups, groups[1:]))
    return dx, dz, int(np.mean([len(w[0]) for w in wps]))


def replay_table() -> list[str]:
    """Markdown rows: smallest linear-replay gaps of format-2 versus format-1-style waypoints."""
    robot = load_robot("paper")
    rows = ["| scene | waypoints | per arm | file KB | min d_x gap m (0.20) | min d_z gap m (0.30) |", "|---|---|---|---|---|---|"]
    for n, seed in ((50, 3), (100, 5)):
        scene = make_scene(robot, n, np.random.default_rng(seed), "clustered")
        res = get_planner("tao-ga").solve(robot, scene, seed=0)
        content = plan_to_dict(res.plan, res.result, robot, scene, planner="tao-ga")
        size_kb = len(json.dumps(content, indent=1)) / 1024
        for label, thin in (("format 1 (move ends)", True), ("format 2 (shared grid)", False)):
            dx, dz, per_arm = _min_gaps(content, thin)
            rows.append(f"| clustered {n}, seed {seed} | {label} | {per_arm} | {size_kb:.0f} | {dx:.4f} | {dz:.4f} |")
    return rows


if __name__ == "__main__":
    print(f"machine: {platform.node()} {platform.machine()}, python {platform.python_version()}")
    print("\n".join(refusal_table()))
    print()
    print("\n".join(replay_table()))
