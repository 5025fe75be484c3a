"""bench_label_scaling's held-out chunks and the CPU it charges each chunk."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from bench_label_scaling import chunk_cpu_s, split  # noqa: E402


def _run(root: Path, name: str, chunks: int, cpu: list[float]) -> Path:
    run = root / name
    (run / "expert" / "r01").mkdir(parents=True)
    (run / "expert" / "r02").mkdir()
    for k in range(chunks):
        (run / "expert" / "r01" / f"part{k:03d}.npz").write_bytes(b"")
    (run / "expert" / "r02" / "part000.npz").write_bytes(b"")  # a later round's: another student's labels
    rows = ["phase,step,phase_cpu_s,run_cpu_s,session_wall_s,utc"]
    rows += [f"expert-record-r1,0,{c},0,0,t" for c in cpu]
    (run / "timing.csv").write_text("\n".join(rows) + "\n")
    return run


def test_split_holds_out_whole_chunks_alternately_and_only_the_first_round(tmp_path: Path) -> None:
    """Every 4th chunk of each run is held out (stop, score, stop, ...); the rest train; round 2 is ignored."""
    a, b = _run(tmp_path, "a", 8, [1.0] * 8), _run(tmp_path, "b", 4, [1.0] * 4)
    train, stop, score = split([a, b], 4)
    names = lambda ps: [f"{p.parents[2].name}{p.stem[-1]}" for p in ps]  # noqa: E731
    assert names(stop) == ["a3", "a7"] and names(score) == ["b3"]
    assert names(train) == ["a0", "b0", "a1", "b1", "a2", "b2", "a4", "a5", "a6"]


def test_chunk_cpu_charges_the_first_chunk_at_the_median(tmp_path: Path) -> None:
    """The first chunk's row holds the run's start-up, so it is charged the median of the others."""
    run = _run(tmp_path, "a", 4, [30.0, 2.0, 4.0, 9.0])
    cpu = chunk_cpu_s(run)
    assert list(cpu.values()) == pytest.approx([4.0, 2.0, 4.0, 9.0])
