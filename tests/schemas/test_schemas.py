"""JSON Schemas: shipped in the package, met by what harvestplan writes, enforced on what it reads."""

from __future__ import annotations

import json
from importlib import resources

import pytest

import harvestplan as hp
from harvestplan.cli.main import main
from harvestplan.errors import PlanError, SceneError
from harvestplan.export.plan_file import read_plan
from harvestplan.schemas import SCHEMAS, load_schema, schema_errors


def test_schemas_ship_as_package_data():
    """Each schema is a file inside the installed package, with its format as $id."""
    for name, file in SCHEMAS.items():
        assert resources.files("harvestplan.schemas").joinpath(file).is_file()
        assert "/" in load_schema(name)["$id"]


def test_written_files_match_their_schemas(paper, scene25, tmp_path, capsys):
    """A saved plan, a JSON scene and `plan --json` validate against their schemas."""
    sol = hp.solve(paper, scene25, planner="nearest")
    plan = json.loads(sol.save(tmp_path / "p.json").read_text())
    assert schema_errors(plan, "plan") == []
    hp.save_scene(scene25, tmp_path / "s.json")
    assert schema_errors(json.loads((tmp_path / "s.json").read_text()), "scene") == []
    assert main(["plan", "--planner", "nearest", "--out", str(tmp_path / "q.json"), "--json"]) == 0
    assert schema_errors(json.loads(capsys.readouterr().out), "result") == []


def test_plan_of_another_version_is_refused_naming_the_version(paper, scene25, tmp_path):
    """A harvestplan-plan/3 file is refused with the versions this release reads."""
    content = json.loads(hp.solve(paper, scene25, planner="nearest").save(tmp_path / "p.json").read_text())
    content["format"] = "harvestplan-plan/3"
    (tmp_path / "p2.json").write_text(json.dumps(content))
    with pytest.raises(PlanError, match=r"harvestplan-plan/3.*reads.*harvestplan-plan/2"):
        read_plan(tmp_path / "p2.json")


def test_schema_violation_is_one_line_naming_the_place(paper, scene25, tmp_path):
    """A waypoint with a text time is refused with the path inside the file."""
    content = json.loads(hp.solve(paper, scene25, planner="nearest").save(tmp_path / "p.json").read_text())
    content["arms"][1]["waypoints"]["t_s"][0] = "soon"
    (tmp_path / "bad.json").write_text(json.dumps(content))
    with pytest.raises(PlanError, match=r"at arms/1/waypoints/t_s/0: 'soon' is not of type 'number'") as info:
        read_plan(tmp_path / "bad.json")
    assert "\n" not in str(info.value)


def test_scene_schema_is_enforced_on_read(tmp_path):
    """A JSON scene of another version, or with a non-text name, is refused."""
    (tmp_path / "v2.json").write_text(json.dumps({"format": "harvestplan-scene/2", "positions_m": [[0.5, 0.1, 1.0]]}))
    with pytest.raises(SceneError, match="reads harvestplan-scene/1"):
        hp.load_scene(tmp_path / "v2.json")
    (tmp_path / "n.json").write_text(json.dumps({"name": 3, "positions_m": [[0.5, 0.1, 1.0]]}))
    with pytest.raises(SceneError, match="at name: 3 is not of type 'string'|name must be a string"):
        hp.load_scene(tmp_path / "n.json")
