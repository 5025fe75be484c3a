"""CPU time of a training run, phase by phase, across resumes (``timing.csv`` in the run folder).

Each row is one mark: the phase that just ended (``record``, ``clone``, ``ppo``, ``final-eval``),
the PPO step, the CPU seconds of that phase (this process, user + sys, since the previous mark),
the run's cumulative CPU seconds (carried over from the previous session's last row on
``--resume``), and the wall-clock time. The run's total CPU is the last row's ``run_cpu_s``.
"""

from __future__ import annotations

import csv
import time
from datetime import datetime, timezone
from pathlib import Path

COLUMNS = ("phase", "step", "phase_cpu_s", "run_cpu_s", "session_wall_s", "utc")


def previous_run_cpu_s(path: Path) -> float:
    """``run_cpu_s`` of the last row of an existing ``timing.csv`` (0 when there is none)."""
    if not path.is_file():
        return 0.0
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return float(rows[-1]["run_cpu_s"]) if rows else 0.0


class CpuLedger:
    """Appends phase marks to ``path``; CPU is :func:`time.process_time` (the process since it started)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.base_cpu_s = previous_run_cpu_s(self.path)
        self._last_cpu_s = 0.0
        self._t0 = time.perf_counter()

    def mark(self, phase: str, step: int) -> float:
        """Append a row for the phase that just ended; returns its CPU seconds."""
        now = time.process_time()
        phase_s, self._last_cpu_s = now - self._last_cpu_s, now
        new = not self.path.exists()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", newline="") as fh:
            w = csv.writer(fh)
            if new:
                w.writerow(COLUMNS)
            w.writerow([phase, int(step), f"{phase_s:.1f}", f"{self.base_cpu_s + now:.1f}",
                        f"{time.perf_counter() - self._t0:.1f}",
                        datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")])
        return phase_s
