"""Edge validation helpers: numbers, budgets, seeds, output paths, bounded JSON and TOML."""

from __future__ import annotations

import math

import pytest

from harvestplan.errors import RobotDescriptionError, SceneError
from harvestplan.util.validate import (
    MAX_TOML_KEY_PARTS,
    BadOptionError,
    OutputPathError,
    check_budget,
    check_float,
    check_int,
    check_output_dir,
    check_outputs,
    check_seed,
    loads_json_bounded,
    loads_toml_bounded,
)


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan, -5.0, 0.0, 1e9, "3", True])
def test_budget_refuses_non_finite_negative_huge_and_wrong_types(bad):
    """A time budget must be a finite number in (0, one day]."""
    with pytest.raises(BadOptionError):
        check_budget(bad)


def test_budget_seed_and_int_accept_good_values():
    """None (planner default), small budgets, seeds >= 0 and integers in range pass through."""
    assert check_budget(None) is None and check_budget(2) == 2.0
    assert check_seed(0) == 0 and check_seed(2**40) == 2**40
    assert check_int(5, "n", 1, 10) == 5 and check_float(0.5, "x", 0.0, 1.0) == 0.5


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1", 2**64])
def test_seed_refuses(bad):
    """Seeds are integers in [0, 2**63 - 1]; bools, floats and strings are refused."""
    with pytest.raises(BadOptionError):
        check_seed(bad)


def test_outputs_distinct_writable_and_not_inputs(tmp_path):
    """Two outputs on one path, an output that is an input, a folder or a path under a file are refused; nothing is created."""
    a, scene = tmp_path / "a.json", tmp_path / "scene.csv"
    scene.write_text("x")
    with pytest.raises(OutputPathError, match="two outputs"):
        check_outputs([a, tmp_path / "." / "a.json"])
    with pytest.raises(OutputPathError, match="also an input"):
        check_outputs([scene], inputs=[scene])
    with pytest.raises(OutputPathError, match="is a folder"):
        check_outputs([tmp_path])
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_outputs([scene / "x.json"])
    assert check_outputs([a, None, tmp_path / "new" / "b.png"]) == [a, tmp_path / "new" / "b.png"]
    check_output_dir(tmp_path / "run" / "deeper")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.csv"]


def test_bounded_json_and_toml():
    """Deep nesting, long dotted keys and NaN are refused with the given error class; normal files parse."""
    with pytest.raises(SceneError, match="nests deeper"):
        loads_json_bounded("[" * 1000 + "]" * 1000, "f", SceneError)
    with pytest.raises(SceneError, match="NaN"):
        loads_json_bounded('{"a": NaN}', "f", SceneError)
    assert loads_json_bounded('{"a": [1, 2]}', "f", SceneError) == {"a": [1, 2]}
    with pytest.raises(RobotDescriptionError, match="dotted parts"):
        loads_toml_bounded("a" + ".a" * MAX_TOML_KEY_PARTS + " = 1", "f", RobotDescriptionError)
    with pytest.raises(RobotDescriptionError, match="dotted parts"):
        loads_toml_bounded("a" + ".a" * 100_000 + " = 1", "f", RobotDescriptionError)  # was > 60 s in tomllib
    assert loads_toml_bounded("[a.b]\nc.d = 1\n", "f", RobotDescriptionError) == {"a": {"b": {"c": {"d": 1}}}}
