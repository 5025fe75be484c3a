"""Scene files: CSV and JSON round trips, and a specific SceneError for every kind of bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from harvestplan.errors import HarvestPlanError, SceneError
from harvestplan.robot.io import paper_robot
from harvestplan.scene.generators import uniform_scene, with_drops, with_new_detections, with_position_noise, with_retries
from harvestplan.scene.io import load_scene, read_csv, save_scene, scene_from_dict
from harvestplan.scene.scene import Scene


def _dynamic_scene() -> Scene:
    rng = np.random.default_rng(3)
    s = uniform_scene(paper_robot(), 30, rng)
    s = with_drops(with_retries(s, rng, 0.5), rng, 0.5)
    s = with_new_detections(s, rng, 0.3, 40.0)
    return with_position_noise(s, rng, 0.01)


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_static_round_trip(suffix: str, tmp_path: Path) -> None:
    """Positions survive a CSV or JSON round trip bit for bit."""
    s = uniform_scene(paper_robot(), 25, np.random.default_rng(0))
    save_scene(s, tmp_path / f"s{suffix}")
    back = load_scene(tmp_path / f"s{suffix}")
    assert back == s and back.num_fruits == 25


def test_csv_keeps_attempts(tmp_path: Path) -> None:
    """The optional fourth CSV column carries the attempts each fruit needs."""
    s = with_retries(uniform_scene(paper_robot(), 40, np.random.default_rng(1)), np.random.default_rng(2), 0.5)
    save_scene(s, tmp_path / "s.csv")
    back = read_csv(tmp_path / "s.csv")
    assert np.array_equal(back.attempts_needed, s.attempts_needed) and np.any(s.attempts_needed == 2)


def test_json_keeps_every_hidden_field(tmp_path: Path) -> None:
    """JSON carries attempts, drops, detection times and observed positions."""
    s = _dynamic_scene()
    save_scene(s, tmp_path / "s.json")
    assert load_scene(tmp_path / "s.json") == s


def test_csv_header_and_comments_optional(tmp_path: Path) -> None:
    """A header line (x,y,z or x_m,...), comments and blank lines are accepted."""
    for text in ("x,y,z\n0.1,0.1,1.0\n\n0.2,0.2,1.1\n", "# from camera 3\nx_m,y_m,z_m\n0.1,0.1,1.0\n0.2,0.2,1.1\n",
                 "0.1, 0.1, 1.0\n0.2, 0.2, 1.1\n"):
        p = tmp_path / "s.csv"
        p.write_text(text, encoding="utf-8")
        assert np.allclose(read_csv(p).positions_m, [[0.1, 0.1, 1.0], [0.2, 0.2, 1.1]])


def test_public_view_hides_the_hidden_facts() -> None:
    """Planners see observed positions, one attempt each, and no late fruits."""
    s = _dynamic_scene()
    p = s.public()
    assert np.array_equal(p.positions_m, s.observed_m)
    assert np.all(p.attempts_needed == 1) and np.all(p.drop_attempt == 0)
    assert np.all(np.isinf(p.appear_time_s[s.appear_time_s > 0])) and np.all(p.appear_time_s[s.appear_time_s == 0] == 0)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0.1,0.1\n", "expected 3 or 4 columns"),
        ("0.1,0.1,1.0,1,7\n", "expected 3 or 4 columns"),
        ("0.1,apple,1.0\n", "'apple' is not a number"),
        ("0.1,nan,1.0\n", "every coordinate must be finite"),
        ("0.1,0.1,inf\n", "every coordinate must be finite"),
        ("0.1,0.1,-Infinity\n", "every coordinate must be finite"),
        ("0.1,0.1,1.0,0\n", "attempts must be an integer in \\[1, 1000\\]"),
        ("0.1,0.1,1.0,1.5\n", "attempts must be an integer in \\[1, 1000\\]"),
        ("0.1,0.1,1.0,2\n0.2,0.2,1.0\n", "expected 4 columns like the first line"),
        ("x_m,y_m,z_m\n0.1,0.2,1,5\n", "expected 3 columns.*comma decimal"),
        ("0,5;0,1;1,2\n", "separated by ';'"),
        ('"0,5","0,1","1,2"\n', "use '.' as the decimal point"),
        ("x_m,y_m,height\n0.1,0.1,1.0\n", "unknown column 'height'"),
        ("x_m,y_m,x_mm\n0.1,0.1,1.0\n", "column 'x' appears twice"),
        ("x_m,y_m,attempts\n0.1,0.1,1\n", "no column for z"),
    ],
)
def test_malformed_csv_raises(text: str, match: str, tmp_path: Path) -> None:
    """Malformed CSV rows raise SceneError naming the row and the problem."""
    p = tmp_path / "bad.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError, match=match) as info:
        read_csv(p)
    assert isinstance(info.value, HarvestPlanError)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{\"positions_m\": [[0.1, 0.1, 1.0]", "is not valid JSON"),
        ("[[0.1, 0.1, 1.0]]", "'positions_m' list"),
        ("{\"points\": []}", "'positions_m' list"),
        ("{\"positions_m\": [[0.1, 0.1]]}", "shape \\[n, 3\\]|malformed scene"),
        ("{\"positions_m\": [[0.1, \"a\", 1.0]]}", "malformed scene"),
        ("{\"positions_m\": [[0.1, NaN, 1.0]]}", "holds NaN; every number must be finite"),
        ("{\"positions_m\": [[0.1, 0.1, Infinity]]}", "holds Infinity; every number must be finite"),
        ("{\"positions_m\": [[0.1, \"0.1\", 1.0]]}", "every value must be a JSON number"),
        ("{\"positions_m\": [[0.1, true, 1.0]]}", "every value must be a JSON number"),
        ("{\"positions_m\": [[0.1, 0.1, 1.0]], \"attempts_needed\": [1.7]}", "one integer"),
        ("{\"positions_m\": [[0.1, 0.1, 1.0]], \"colour\": 1}", "unknown key"),
        ("[" * 5000 + "]" * 5000, "nests deeper"),
        ("{\"positions_m\": [[0.1, 0.1, 1.0]], \"attempts_needed\": [0]}", "attempts_needed must be one integer >= 1"),
        ("{\"positions_m\": [[0.1, 0.1, 1.0]], \"appear_time_s\": [-1]}", "^bad.json: appear_time_s must be one time >= 0"),
        ("{\"positions_m\": [[0.1, 0.1, 1.0]], \"drop_attempt\": [-2]}", "^bad.json: drop_attempt must be one integer >= 0"),
    ],
)
def test_malformed_json_raises(text: str, match: str, tmp_path: Path) -> None:
    """Malformed JSON scenes raise SceneError naming the problem."""
    p = tmp_path / "bad.json"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(SceneError, match=match):
        load_scene(p)


def test_nan_and_inf_in_arrays_raise() -> None:
    """A NaN or infinite coordinate given directly to a Scene raises SceneError naming the fruit."""
    for bad in (math.nan, math.inf, -math.inf):
        pos = np.array([[0.1, 0.1, 1.0], [0.2, bad, 1.0]])
        with pytest.raises(SceneError, match="fruit 1 has a NaN or infinite coordinate"):
            Scene(pos)
    with pytest.raises(SceneError, match="shape \\[n, 3\\]"):
        Scene(np.zeros((4, 2)))
    with pytest.raises(SceneError, match="observed positions must be finite"):
        Scene(np.zeros((1, 3)), observed_m=np.array([[0.0, math.nan, 0.0]]))


def test_bad_paths_raise(tmp_path: Path) -> None:
    """A missing file or an unknown extension raises SceneError."""
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "none.csv")
    (tmp_path / "s.txt").write_text("0,0,0\n", encoding="utf-8")
    with pytest.raises(SceneError, match="use .csv or .json"):
        load_scene(tmp_path / "s.txt")
    with pytest.raises(SceneError, match="use .csv or .json"):
        save_scene(Scene(np.zeros((1, 3))), tmp_path / "s.xml")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(SceneError, match="cannot read scene file"):
        read_csv(tmp_path / "bin.csv")


def test_empty_scene_round_trip(tmp_path: Path) -> None:
    """A scene with no fruit is valid and round-trips."""
    s = Scene(np.zeros((0, 3)))
    save_scene(s, tmp_path / "e.json")
    save_scene(s, tmp_path / "e.csv")
    assert load_scene(tmp_path / "e.json").num_fruits == 0 and load_scene(tmp_path / "e.csv").num_fruits == 0
    assert scene_from_dict({"positions_m": []}).num_fruits == 0


def test_csv_header_names_units_and_bom(tmp_path: Path) -> None:
    """Columns are read by header name in any order, units in names convert, and a UTF-8 BOM is accepted."""
    p = tmp_path / "s.csv"
    for text in ("x_m,z_m,y_m\n0.1,1.0,0.2\n", "\ufeffx,y,z\n0.1,0.2,1.0\n", "z (mm),x [cm],y_m\n1000,10,0.2\n",
                 "attempts,x_m,y_m,z_m\n1,0.1,0.2,1.0\n"):
        p.write_text(text, encoding="utf-8")
        assert np.allclose(read_csv(p).positions_m, [[0.1, 0.2, 1.0]]), text
    p.write_text("y_m,x_m,z_m,attempts\n0.2,0.1,1.0,2\n", encoding="utf-8")
    assert read_csv(p).attempts_needed.tolist() == [2]


def test_csv_with_nul_or_bare_cr_is_a_scene_error(tmp_path):
    """Bytes the csv module refuses (a bare CR before NUL) give a SceneError naming the file, not csv.Error."""
    p = tmp_path / "bad.csv"
    p.write_bytes(b"\r\x00")
    with pytest.raises(SceneError, match="bad.csv line 1: not a readable CSV scene"):
        read_csv(p)
