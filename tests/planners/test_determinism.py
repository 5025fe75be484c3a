"""With an iteration or evaluation stop, the same seed gives the same plan file in any process."""

from __future__ import annotations

import subprocess
import sys

# each fresh process plans the same scene with every search planner and writes the plan files
SCRIPT = """
import sys
from harvestplan.cli.main import main
out = sys.argv[1]
for planner, stop in (("lns", "iterations=30"), ("best", "evaluations=4000"), ("cpsat", "iterations=5"),
                      ("exact", "iterations=3")):
    args = ["plan", "--planner", planner, "--stop", stop, "--seed", "3", "--out", f"{out}/{planner}.json"]
    assert main(args) == 0, planner
"""


def test_two_fresh_processes_write_identical_plan_files(tmp_path):
    """Two fresh interpreters write byte-identical plan files for lns, best (its GA starts included), cpsat and exact."""
    dirs = [tmp_path / "a", tmp_path / "b"]
    for d in dirs:
        d.mkdir()
        subprocess.run([sys.executable, "-c", SCRIPT, str(d)], check=True, capture_output=True, timeout=600)
    names = sorted(p.name for p in dirs[0].iterdir())
    assert len(names) == 4
    for name in names:
        assert (dirs[0] / name).read_bytes() == (dirs[1] / name).read_bytes(), name
