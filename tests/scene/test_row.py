"""Orchard rows: generation, validation, files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harvestplan.errors import SceneError
from harvestplan.scene.row import Canopy, Row, orchard_row
from harvestplan.scene.row_io import load_row, save_row
from harvestplan.scene.scene import Scene


def test_generated_row_is_seeded_and_inside_the_row():
    """Same seed, same row; every fruit lies on the row, in the canopy band, sorted along x."""
    a = orchard_row(np.random.default_rng(1), length_m=8.0, fruits_per_m=40.0)
    b = orchard_row(np.random.default_rng(1), length_m=8.0, fruits_per_m=40.0)
    assert a.scene == b.scene and np.array_equal(a.tree_x_m, b.tree_x_m)
    p = a.scene.positions_m
    c = Canopy()
    assert np.all((p[:, 0] >= 0) & (p[:, 0] <= 8.0)) and np.all(np.diff(p[:, 0]) >= 0)
    assert np.all((p[:, 2] >= c.z_min_m) & (p[:, 2] <= c.z_max_m))
    assert len(a.tree_x_m) == 8
    assert 25 < a.density_per_m < 55


def test_tree_family_rows():
    """Trees laid out by a scene family stay in their canopy boxes; unknown names are refused."""
    row = orchard_row(np.random.default_rng(2), length_m=4.0, fruits_per_m=30.0, tree_family="top-heavy")
    z = row.scene.positions_m[:, 2]
    assert row.num_fruits > 0 and np.median(z) > 1.4
    with pytest.raises(SceneError, match="tree family"):
        orchard_row(np.random.default_rng(2), length_m=2.0, tree_family="nope")


def test_row_validation():
    """Fruit off the row and late detections are refused with a clear message."""
    with pytest.raises(SceneError, match="length_m"):
        Row(Scene(np.array([[3.0, 0.1, 1.0]])), 2.0)
    with pytest.raises(SceneError, match="late detections"):
        Row(Scene(np.array([[1.0, 0.1, 1.0]]), appear_time_s=np.array([5.0])), 2.0)


def test_row_files_round_trip(tmp_path):
    """JSON keeps everything; CSV keeps positions and derives the length; scene JSON reads as a row."""
    row = orchard_row(np.random.default_rng(3), length_m=3.0, fruits_per_m=20.0)
    save_row(row, tmp_path / "r.json")
    back = load_row(tmp_path / "r.json")
    assert back.scene == row.scene and back.length_m == 3.0 and np.array_equal(back.tree_x_m, row.tree_x_m)
    save_row(row, tmp_path / "r.csv")
    csv_back = load_row(tmp_path / "r.csv")
    assert np.allclose(csv_back.scene.positions_m, row.scene.positions_m) and csv_back.length_m == 3.0
    (tmp_path / "s.json").write_text(json.dumps({"positions_m": [[0.5, 0.1, 1.0], [1.5, 0.2, 0.8]]}))
    assert load_row(tmp_path / "s.json").num_fruits == 2
    with pytest.raises(SceneError, match="extension"):
        save_row(row, tmp_path / "r.txt")
