"""bench_value_lookahead end to end at a toy size: labelled states, a one-epoch fit, the offline table, one plan."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import bench_value_lookahead as bench  # noqa: E402


def _main(monkeypatch: pytest.MonkeyPatch, *argv: str) -> None:
    monkeypatch.setattr(sys, "argv", ["bench_value_lookahead.py", *argv])
    bench.main()


def test_data_train_offline_plan_at_10_fruits(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:  # noqa: ANN001
    """The four commands run at 10 fruits, the data step resumes from its parts, and the value file plans."""
    val, train, value = tmp_path / "val", tmp_path / "train", tmp_path / "value"
    _main(monkeypatch, "data", str(val), "--split", "val", "--sizes", "10", "--scenes", "1")
    _main(monkeypatch, "data", str(train), "--sizes", "10", "--scenes", "1")
    first = (train / "part_0010.npz").read_bytes()
    _main(monkeypatch, "data", str(train), "--sizes", "10", "--scenes", "1")  # resumes: the part is kept
    assert (train / "part_0010.npz").read_bytes() == first
    _main(monkeypatch, "train", str(value), "--data", str(train), "--val", str(val), "--epochs", "1", "--threads", "1")
    assert value.with_suffix(".json").is_file()
    _main(monkeypatch, "offline", str(val), "--value", str(value))
    out = capsys.readouterr().out
    assert "10 fruits: held-out RMSE of V" in out and "student argmax" in out
    _main(monkeypatch, "plan", "--value", str(value), "--sizes", "10", "--scenes", "1", "--k", "0,2")
    lines = capsys.readouterr().out.splitlines()
    assert any("lookahead 2: / greedy" in ln and "fruits left 0" in ln for ln in lines)
