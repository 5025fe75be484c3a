"""Plan file size: the line-oriented layout (util/json_layout.py) against one value a line.

Run:  python benchmarks/bench_plan_file.py

For greedy plans on uniform scenes (seed 0) of 25, 100 and 200 fruits, writes the plan file
with :func:`harvestplan.export.plan_file.write_plan` (``reproducible=True``) and compares it
with the same content as ``json.dumps(indent=1)`` (the writer before) and without any
whitespace (the floor for this content): bytes, lines, longest line, and the CPU seconds
of laying the text out. Checks that the file reads back equal. Prints a markdown table.
"""

from __future__ import annotations

import json
import platform
import tempfile
import time
from pathlib import Path

from harvestplan.export.plan_file import read_plan, write_plan
from harvestplan.planners.registry import get_planner
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import make_scene
from harvestplan.seeds import layout_rng
from harvestplan.util.json_layout import dumps_layout


def _cpu_s(fn) -> float:  # noqa: ANN001
    t0 = time.process_time()
    for _ in range(3):
        fn()
    return (time.process_time() - t0) / 3


def main() -> None:
    robot = paper_robot()
    rows = ["| fruits | layout | bytes | ratio | lines | longest line | layout CPU s |", "|---:|---|---:|---:|---:|---:|---:|"]
    with tempfile.TemporaryDirectory() as tmp:
        for n in (25, 100, 200):
            scene = make_scene(robot, n, layout_rng(0))
            res = get_planner("greedy").solve(robot, scene, seed=0)
            path = Path(tmp) / f"plan{n}.json"
            write_plan(path, res.plan, res.result, robot, scene, planner="greedy", reproducible=True)
            text = path.read_text(encoding="utf-8")
            content = json.loads(text)
            assert read_plan(path)[1] == content
            old = json.dumps(content, indent=1)
            assert text == dumps_layout(content)
            for label, body, fn in (
                ("indent=1 (before)", old, lambda c=content: json.dumps(c, indent=1)),
                ("dumps_layout (now)", text, lambda c=content: dumps_layout(c)),
                ("no whitespace", json.dumps(content, separators=(",", ":")), None),
            ):
                lines = body.splitlines()
                cpu = f"{_cpu_s(fn):.3f}" if fn is not None else "-"
                rows.append(f"| {n} | {label} | {len(body.encode()):,} | {len(body) / len(old):.2f} | {len(lines):,} | "
                            f"{max(map(len, lines)):,} | {cpu} |")
    print(f"plan file layout, {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
