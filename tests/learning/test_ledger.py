"""The CPU ledger of a training run: phase rows, cumulative CPU carried across resumes."""

from __future__ import annotations

import csv

from harvestplan.learning.ledger import CpuLedger, previous_run_cpu_s


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_marks_append_phases_and_a_resumed_session_continues_the_total(tmp_path):
    """Each mark is one row; a second ledger on the same file adds its CPU to the first's total."""
    path = tmp_path / "timing.csv"
    first = CpuLedger(path)
    sum(i * i for i in range(200_000))
    first.mark("record", 0)
    first.mark("ppo", 64)
    total = previous_run_cpu_s(path)
    rows = _rows(path)
    assert [r["phase"] for r in rows] == ["record", "ppo"] and rows[1]["step"] == "64"
    assert total > 0 and float(rows[1]["run_cpu_s"]) >= float(rows[0]["run_cpu_s"])
    second = CpuLedger(path)
    second.mark("ppo", 128)
    assert second.base_cpu_s == total and previous_run_cpu_s(path) >= 2 * total - 0.1


def test_no_file_means_no_earlier_cpu(tmp_path):
    """A run folder without timing.csv starts its total at 0."""
    assert previous_run_cpu_s(tmp_path / "timing.csv") == 0.0
